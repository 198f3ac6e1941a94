//! The camera box: frame sources, the tracking loop and packet sinks behind the `traxbox` CLI.
