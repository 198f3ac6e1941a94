//! traxbox profiles (under construction).
