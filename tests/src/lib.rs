//! End-to-end harnesses across crates; the tests themselves live in tests/tests.
//!
//! [`blackbox`] plays whole games of Train Trax through pixels, as the thesis's players did:
//! a scripted player acts on a simulated table, the real daemon (tracker, wire, writer)
//! renders and tracks every frame in a virtual box, the packets cross a pseudo-terminal to
//! the host's link, and the real game runs on its fixed time step. Since the harness knows
//! the truth, each ending is classified exactly: the player's fault, the program's, or grey.
//!
//! [`slides`] measures cards slid by a fingertip through the daemon and the wire (issue 27):
//! the slide sequences, their two seed sets and the figures.
//!
//! [`e2e`] holds the checks the end-to-end tests share (sim_to_host over a pty, tcp_link
//! over TCP).

pub mod blackbox;
pub mod e2e;
pub mod slides;
