//! The desktop window: a rendered frame in, pixels on screen and the player's keys and mouse out.
//!
//! minifb loads X11 or Wayland libraries at run time, so building needs no -dev packages;
//! a machine without a display gets a clear error (never a panic) that names `--headless`.

use minifb::{Key, KeyRepeat, MouseButton, MouseMode, Window as MiniWindow, WindowOptions};

use crate::render::Renderer;

/// What the player did since the last frame.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Input {
    /// Close asked (Esc, Q or the window's close button).
    pub quit: bool,
    /// D was pressed: toggle the debug overlay.
    pub toggle_debug: bool,
    /// Mouse position in frame pixels, when over the window.
    pub mouse: Option<(f32, f32)>,
    /// Left button held.
    pub mouse_down: bool,
    /// Wheel steps this frame (positive away from the user).
    pub wheel: f32,
}

/// A window showing the renderer's frames.
pub struct Window {
    inner: MiniWindow,
    buffer: Vec<u32>,
}

/// Why no window could be opened, with what to do instead: on X11/Wayland systems, when
/// neither DISPLAY nor WAYLAND_DISPLAY is set; never on Windows and macOS (a desktop session
/// has no such variable: the window system is always there).
#[cfg(not(all(unix, not(target_os = "macos"))))]
pub fn no_display_message() -> Option<String> {
    None
}

/// Why no window could be opened, with what to do instead: on X11/Wayland systems, when
/// neither DISPLAY nor WAYLAND_DISPLAY is set; never on Windows and macOS.
#[cfg(all(unix, not(target_os = "macos")))]
pub fn no_display_message() -> Option<String> {
    let set = |k: &str| std::env::var_os(k).is_some_and(|v| !v.is_empty());
    if set("DISPLAY") || set("WAYLAND_DISPLAY") {
        None
    } else {
        Some(
            "no display found (DISPLAY/WAYLAND_DISPLAY unset): run with --headless --record DIR, or under xvfb-run"
                .into(),
        )
    }
}

impl Window {
    /// Opens a `width` x `height` window titled `title`, paced at 60 fps.
    pub fn open(title: &str, width: usize, height: usize) -> Result<Window, String> {
        if let Some(m) = no_display_message() {
            return Err(m);
        }
        let opts = WindowOptions {
            resize: false,
            ..WindowOptions::default()
        };
        let mut inner = MiniWindow::new(title, width, height, opts).map_err(|e| {
            format!("cannot open a window ({e}): check the desktop session, or run with --headless --record DIR")
        })?;
        inner.set_target_fps(60);
        Ok(Window {
            inner,
            buffer: Vec::with_capacity(width * height),
        })
    }

    /// Shows the renderer's last frame (waits for the 60 fps pace) and returns the input.
    pub fn present(&mut self, r: &Renderer) -> Result<Input, String> {
        r.to_0rgb(&mut self.buffer);
        self.inner
            .update_with_buffer(&self.buffer, r.width() as usize, r.height() as usize)
            .map_err(|e| format!("the window failed: {e}"))?;
        let w = &self.inner;
        Ok(Input {
            quit: !w.is_open() || w.is_key_down(Key::Escape) || w.is_key_down(Key::Q),
            toggle_debug: w.is_key_pressed(Key::D, KeyRepeat::No),
            mouse: w.get_mouse_pos(MouseMode::Discard),
            mouse_down: w.get_mouse_down(MouseButton::Left),
            wheel: w.get_scroll_wheel().map(|(_, y)| y).unwrap_or(0.0),
        })
    }
}
