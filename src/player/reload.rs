//! The timeline being played: the one given, or a `--timeline` file that
//! is reloaded when it changes, so a scene can be edited while it plays.

use super::Player;
use crate::intro::Watched;
use raytro_engine::timeline::Timeline;
use std::path::PathBuf;
use std::time::Duration;

/// How often a `--timeline` file is checked for changes.
pub const POLL: Duration = Duration::from_millis(250);

/// The timeline being played: the one given, or a file reloaded on change.
pub enum Timelines {
    Fixed(Timeline),
    Watched(Watched, PathBuf),
}

impl Timelines {
    pub fn current(&self) -> &Timeline {
        match self {
            Timelines::Fixed(t) => t,
            Timelines::Watched(w, _) => &w.timeline,
        }
    }
}

impl Player<'_> {
    /// Reloads a watched timeline file that changed; a broken edit is one
    /// line on stderr and the last good version plays on.
    pub(super) fn reload(&mut self) {
        let Timelines::Watched(watched, path) = &mut self.timelines else { return };
        match watched.poll() {
            None => {}
            Some(Ok(())) => {
                eprintln!("reloaded {}", path.display());
                self.generation += 1;
                self.sound.set_duration(watched.timeline.duration());
                if let Some(view) = &self.view {
                    view.window.request_redraw();
                }
            }
            Some(Err(line)) => eprintln!("raytro: {line}"),
        }
    }
}
