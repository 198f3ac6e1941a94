//! The virtual camera (under construction).
