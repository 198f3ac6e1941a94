//! The virtual box and the demo player as a source of the host's frame loop: game state in,
//! moves of virtual tags (the player's and the mouse's) and frames on request out.

use host_game::app::{Driver, Pointer, PointerAt, Stepper};
use host_game::game::{GameState, Vec2};

use crate::player::DemoPlayer;
use crate::vbox::VirtualBox;

/// One wheel notch turns a grabbed tag by this much (degrees).
const WHEEL_TURN_DEG: f32 = 15.0;

/// The demo's source: the virtual box, its player and the tag the mouse holds.
pub struct DemoDriver {
    vbox: VirtualBox,
    player: DemoPlayer,
    grabbed: Option<usize>,
}

impl DemoDriver {
    /// A driver moving `player`'s tags in `vbox`'s scene.
    pub fn new(vbox: VirtualBox, player: DemoPlayer) -> Self {
        Self {
            vbox,
            player,
            grabbed: None,
        }
    }

    /// The virtual box.
    pub fn vbox(&self) -> &VirtualBox {
        &self.vbox
    }

    /// Board point of the scene's tag `idx`, if there is one.
    fn tag_at(&self, scene: &trax_sim::Scene, idx: usize) -> Option<Vec2> {
        scene
            .tags
            .get(idx)
            .map(|t| self.player.board_frame().to_board([t.x_mm, t.y_mm]))
    }
}

impl Driver for DemoDriver {
    fn advance(&mut self, state: &GameState, dt_s: f64) {
        let shared = self.vbox.scene();
        // A poisoned lock still holds a usable scene (plain data).
        let mut s = shared.lock().unwrap_or_else(|p| p.into_inner());
        self.player.update(state, &mut s, dt_s);
    }

    fn pointer(&mut self, pointer: &Pointer) {
        let at = match pointer.at {
            PointerAt::Away => {
                self.grabbed = None;
                return;
            }
            PointerAt::OffBoard => return,
            PointerAt::Board(at) => at,
        };
        let shared = self.vbox.scene();
        let mut scene = shared.lock().unwrap_or_else(|p| p.into_inner());
        let turn = pointer.wheel.signum()
            * if pointer.wheel != 0.0 {
                WHEEL_TURN_DEG
            } else {
                0.0
            };
        if pointer.down || turn != 0.0 {
            if self.grabbed.is_none() {
                self.grabbed = self.player.grab(&scene, at);
            }
            if let Some(idx) = self.grabbed {
                let to = if pointer.down {
                    at
                } else {
                    self.tag_at(&scene, idx).unwrap_or(at)
                };
                self.player.drag(&mut scene, idx, to, turn);
            }
            if !pointer.down {
                self.grabbed = None;
            }
        } else {
            self.grabbed = None;
        }
    }

    fn error(&self) -> Option<String> {
        self.vbox.error()
    }
}

impl Stepper for DemoDriver {
    fn step(&mut self) -> Result<(), String> {
        if self.vbox.step() {
            Ok(())
        } else {
            Err(self.vbox.error().unwrap_or_else(|| "it ended".into()))
        }
    }
}
