//! Limits every side sizes its buffers by: the box's tracker, the wire and the profiles.

/// Most tags one frame reports: a full game set (3 board, 1 start, 12 track) twice over.
/// The wire's `Frame` holds this many, so it is also the tracker's default and the largest
/// `max_tags` a profile may ask for.
pub const MAX_TAGS: usize = 32;
