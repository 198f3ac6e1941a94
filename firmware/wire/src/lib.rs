//! The traxbox wire protocol (under construction).
#![no_std]
