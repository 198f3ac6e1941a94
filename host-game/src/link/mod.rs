//! The serial link (under construction).
