//! The PC side of traxbox (under construction).
