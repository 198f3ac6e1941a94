//! The table model (under construction).
