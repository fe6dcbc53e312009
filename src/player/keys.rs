//! The player's keys: Esc quits, F covers the screen, W goes back to the
//! window. Keys already down when the window got the focus do nothing until
//! they are let go.

use super::Player;
use winit::event::{ElementState, KeyEvent};
use winit::event_loop::ActiveEventLoop;
use winit::keyboard::{Key, NamedKey};
use winit::window::Fullscreen;

impl Player<'_> {
    /// Only real presses act. On focus winit makes up presses (`synthetic`)
    /// for keys already down, such as a key held at launch; such a key's
    /// auto-repeat then looks like a first press, so it is ignored until
    /// the key is let go.
    pub(super) fn keyboard(&mut self, event_loop: &ActiveEventLoop, event: &KeyEvent, synthetic: bool) {
        let code = event.physical_key;
        match event.state {
            ElementState::Pressed if synthetic => {
                if !self.held.contains(&code) {
                    self.held.push(code);
                }
            }
            ElementState::Released => self.held.retain(|&k| k != code),
            ElementState::Pressed if event.repeat || self.held.contains(&code) => {}
            ElementState::Pressed => self.key(event_loop, &event.logical_key),
        }
    }

    fn key(&mut self, event_loop: &ActiveEventLoop, key: &Key) {
        let Some(view) = &self.view else { return };
        let window = &view.window;
        match key {
            Key::Named(NamedKey::Escape) => event_loop.exit(),
            Key::Character(c) if c.eq_ignore_ascii_case("f") && window.fullscreen().is_none() => {
                self.windowed = window.inner_size();
                window.set_fullscreen(Some(Fullscreen::Borderless(window.current_monitor())));
            }
            Key::Character(c) if c.eq_ignore_ascii_case("w") && window.fullscreen().is_some() => {
                window.set_fullscreen(None);
                let _ = window.request_inner_size(self.windowed);
            }
            _ => {}
        }
    }
}
