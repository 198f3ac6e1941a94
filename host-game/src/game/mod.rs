//! Train Trax rules (under construction).
