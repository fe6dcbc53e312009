//! The player's messages when the display fails: no display, one that
//! cannot be opened, a window that cannot be drawn into. Each is one line,
//! pointing to the headless renderer where that helps.

use std::fmt::Display;
use winit::event_loop::EventLoop;

/// The event loop, or one line saying there is no display to open it on.
pub fn open_event_loop() -> Result<EventLoop<()>, String> {
    let set = |name: &str| std::env::var_os(name).is_some_and(|v| !v.is_empty());
    // Windows always has its desktop.
    #[cfg(unix)]
    if !set("DISPLAY") && !set("WAYLAND_DISPLAY") {
        return Err("no display found (DISPLAY and WAYLAND_DISPLAY are unset); render frames headless with `raytro render`".into());
    }
    // Some back ends panic on a display they cannot open; the user gets the
    // line below instead of the panic's message.
    let hook = std::panic::take_hook();
    std::panic::set_hook(Box::new(|_| {}));
    let opened = std::panic::catch_unwind(EventLoop::new);
    std::panic::set_hook(hook);
    let display = ["WAYLAND_DISPLAY", "DISPLAY"].into_iter().find(|v| set(v)).map(|v| {
        format!("{v}={}", std::env::var_os(v).unwrap_or_default().to_string_lossy())
    });
    let display = display.unwrap_or_default();
    match opened {
        Ok(Ok(event_loop)) => Ok(event_loop),
        Ok(Err(e)) => Err(headless(format!("cannot open the display ({display}): {}", without_location(&e.to_string())))),
        Err(_) => Err(headless(format!("cannot open the display ({display})"))),
    }
}

/// A winit OS error without the source location it starts with.
fn without_location(message: &str) -> &str {
    message.find(".rs:").and_then(|i| message[i..].find(": ").map(|j| &message[i + j + 2..])).unwrap_or(message)
}

/// `what`, on one line, pointing to the headless renderer.
pub fn headless(what: impl Display) -> String {
    format!("{}; render frames headless with `raytro render`", one_line(what))
}

pub fn one_line(text: impl Display) -> String {
    text.to_string().split_whitespace().collect::<Vec<_>>().join(" ")
}

/// Why the window cannot be drawn into, on one line. The usual cause is an X
/// screen whose pixels are not 24-bit true colour, the one format softbuffer
/// writes: that is said plainly, with the depth it has and the one needed.
pub fn surface_failure(error: &softbuffer::SoftBufferError) -> String {
    if let Some(message) = unsupported_depth() {
        return message;
    }
    let reason = match error {
        softbuffer::SoftBufferError::PlatformError(Some(message), _) => message.clone(),
        other => other.to_string(),
    };
    one_line(format!("cannot draw into the window: {reason}"))
}

/// Why the X display in `DISPLAY` cannot be drawn to, if its screen is not
/// 24-bit true colour: asked before any window, because softbuffer may make
/// a surface on such a screen and fail only frames later, once the intro
/// (and its sound) has started. Not asked under Wayland.
pub fn unsupported_depth() -> Option<String> {
    if std::env::var_os("WAYLAND_DISPLAY").is_some_and(|w| !w.is_empty()) {
        return None;
    }
    let depth = x11_depth().filter(|&d| d != 24 && d != 32)?;
    Some(format!("the display's colour depth is {depth} bits, which raytro cannot draw to; it needs a 24-bit (true colour) display"))
}

/// The depth of the default screen of the X display in `DISPLAY`, asked on
/// a connection of its own; None without one.
#[cfg(all(unix, not(target_vendor = "apple")))]
fn x11_depth() -> Option<u8> {
    use x11rb::connection::Connection;
    let (connection, screen) = x11rb::connect(None).ok()?;
    connection.setup().roots.get(screen).map(|s| s.root_depth)
}

#[cfg(not(all(unix, not(target_vendor = "apple"))))]
fn x11_depth() -> Option<u8> {
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn os_errors_lose_their_source_location() {
        assert_eq!(without_location("os error at /src/linux/mod.rs:788: Failed to open"), "Failed to open");
        assert_eq!(without_location("plain"), "plain");
    }

    #[test]
    fn error_lines_are_one_line_and_name_the_headless_renderer() {
        let line = headless("cannot open the display: failed\nto connect");
        assert!(!line.contains('\n') && line.contains("`raytro render`"), "{line}");
    }
}
