//! The running game: the station's wait and departure, the train's speed, and the
//! station taken away once the train is on player track.

use super::events::{EndCause, Event};
use super::state::Phase;
use super::track::{ConnectorRef, PieceId, Presence};
use super::Game;

impl Game {
    pub(super) fn station_tick(&mut self) {
        let Phase::Station { departs_in_s } = self.state.phase else {
            return;
        };
        let go = match departs_in_s {
            Some(_) => {
                let wait = self.ticks_for(self.cfg.station_wait_s);
                let left = wait.saturating_sub(self.game_ticks + 1);
                self.state.phase = Phase::Station {
                    departs_in_s: Some((left as f64 * self.dt()) as f32),
                };
                left == 0
            }
            None => self
                .state
                .piece(PieceId::Station)
                .and_then(|p| p.connector(0))
                .is_some_and(|c| c.joined.is_some()),
        };
        if go {
            self.state.phase = Phase::Running;
            self.departure_tick = Some(self.game_ticks);
            self.events.push(Event::Departure);
        }
    }

    /// Current speed: the departure speed plus the acceleration over the time spent moving
    /// on player track (a carried train does not speed up while it waits). Counted in whole
    /// ticks, so it never drifts and stays deterministic.
    pub(super) fn speed(&self) -> f32 {
        if self.departure_tick.is_none() {
            return 0.0;
        }
        let accel_s = self.accel_ticks as f64 * self.dt();
        (f64::from(self.cfg.departure_speed_mm_s)
            + f64::from(self.cfg.acceleration_mm_s2) * accel_s) as f32
    }

    pub(super) fn running_tick(&mut self) {
        if let Some(t) = self.first_track_tick {
            let due = t + self.ticks_for(self.cfg.station_vanish_s);
            let on_station = self
                .loc
                .is_some_and(|l| l.pieces().contains(&PieceId::Station));
            if self.game_ticks >= due && !on_station && self.state.station_tile.is_some() {
                self.remove_station();
            }
        }
        let carried = self.loc.is_some_and(|l| {
            self.state
                .piece(l.piece())
                .is_some_and(|p| matches!(p.presence, Presence::Lifted | Presence::Missing))
        });
        if carried != self.carried {
            self.carried = carried;
            self.events.push(if carried {
                Event::TrainLifted
            } else {
                Event::TrainSetDown
            });
        }
        if carried {
            // The wait at the end of the line starts again when the card is set down, and
            // is not shown while it is off the table (the carry countdown is). Setting the
            // train's card down is laying a track just in time, the case the wait is for:
            // the box needs a few frames to confirm the card at its new place and the track
            // laid in front of it. Paused instead, a card lifted late in the wait would run
            // off the instant it touched the table; restarted, the wait adds no time the
            // player could use to score (the train stands), and the carry countdown
            // already bounds every lift.
            self.at_end_since = None;
            self.state.end_grace_left_s = None;
            return;
        }
        // At the end of the line the train stands (and does not speed up) while it waits.
        let waiting = self.at_end_since.is_some();
        if self.first_track_tick.is_some() && !waiting {
            self.accel_ticks += 1;
        }
        let dist = if waiting {
            0.0
        } else {
            f64::from(self.speed()) * self.dt()
        };
        let result = self.advance(dist as f32);
        // Still waiting at the end of the line, with this much of the grace left (ticks).
        let left = match result {
            Err(EndCause::NoTrackAhead | EndCause::NotJoined { .. }) => {
                let since = *self.at_end_since.get_or_insert(self.game_ticks);
                let grace = self.ticks_for(self.cfg.end_grace_s);
                grace
                    .checked_sub(self.game_ticks - since)
                    .filter(|&l| l > 0)
            }
            _ => None,
        };
        self.state.end_grace_left_s = left.map(|l| (l as f64 * self.dt()) as f32);
        if left.is_none() {
            self.at_end_since = None;
            if let Err(cause) = result {
                self.end(cause);
            }
        }
    }

    pub(super) fn remove_station(&mut self) {
        self.state.pieces.retain(|p| p.id != PieceId::Station);
        for p in &mut self.state.pieces {
            for c in &mut p.connectors {
                if c.joined.is_some_and(|r| r.piece == PieceId::Station) {
                    let a = ConnectorRef {
                        piece: p.id,
                        edge: c.edge,
                    };
                    let b = ConnectorRef {
                        piece: PieceId::Station,
                        edge: 0,
                    };
                    c.joined = None;
                    self.events.push(Event::Unjoined {
                        a: a.min(b),
                        b: a.max(b),
                    });
                }
            }
        }
        self.state.station_tile = None;
        self.events.push(Event::StationGone);
    }
}
