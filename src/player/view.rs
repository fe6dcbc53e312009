//! The window and the softbuffer surface presenting into it, made anew now
//! and then to work around a leak of softbuffer's present on X11.

use super::display::surface_failure;
use softbuffer::{Context, Surface};
use std::rc::Rc;
use winit::event_loop::OwnedDisplayHandle;
use winit::window::Window;

/// Presents after which the surface and its context are made anew. On X11,
/// softbuffer 0.4's present leaves the sequence number of one request (8
/// bytes) with its connection, which keeps them until events are read from
/// it, and softbuffer never reads any: a looping player grew by about 14 KB
/// every 30 s. A fresh context drops them; 2048 frames is about 30 s at
/// 60 fps, and at most 16 KB.
const RENEW_AFTER: u32 = 2048;

/// The window and the surface presenting into it.
pub struct View {
    pub window: Rc<Window>,
    pub surface: Surface<OwnedDisplayHandle, Rc<Window>>,
    /// The surface's size, physical pixels.
    pub size: (u32, u32),
    /// Frames presented since the surface was made.
    presents: u32,
}

impl View {
    /// A surface for `window` from `context`; the failure is one line.
    pub fn new(context: &Context<OwnedDisplayHandle>, window: Rc<Window>) -> Result<View, String> {
        let surface = Surface::new(context, window.clone()).map_err(|e| surface_failure(&e))?;
        Ok(View { window, surface, size: (0, 0), presents: 0 })
    }

    /// Counts a present; whether the surface is due to be made anew.
    pub fn presented(&mut self) -> bool {
        self.presents += 1;
        self.presents >= RENEW_AFTER
    }
}

/// Whether the window has pixels to show (not minimised).
pub fn showable(window: &Window) -> bool {
    let size = window.inner_size();
    size.width > 0 && size.height > 0 && window.is_minimized() != Some(true)
}
