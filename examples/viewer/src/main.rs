//! A window showing the default scene turning, with the last frame's render time drawn
//! in its corner: `cargo run --release -p viewer`. The scene is prepared once;
//! each frame moves the camera (`Prepared::set_camera`) and renders on the renderer's own
//! threads straight into the window's pixel buffer (softbuffer's `0RGB` u32s are BGRA
//! bytes) through a row stride (`Renderer::render` into `Dest::bgra8`): the frame keeps
//! its size, centred in a larger window, or its middle part (`Dest::region`) is cut to a
//! smaller one. winit and softbuffer open X11 or Wayland at run
//! time (dlopen): building needs no system libraries.
use std::num::NonZeroU32;
use std::rc::Rc;
use std::time::Instant;

use glam::DVec3;
use machband::scene::Camera;
use machband::{Dest, PixelLayout, Prepared, Region, Renderer, Scene};
use winit::application::ApplicationHandler;
use winit::dpi::PhysicalSize;
use winit::event::WindowEvent;
use winit::event_loop::{ActiveEventLoop, EventLoop};
use winit::window::{Window, WindowId};

/// The frame's size in pixels.
const WIDTH: u32 = 800;
const HEIGHT: u32 = 450;
/// One turn of the camera, in seconds.
const TURN_SECONDS: f64 = 12.0;

type Surface = softbuffer::Surface<Rc<Window>, Rc<Window>>;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut scene = Scene::default_scene()?;
    scene.output.width = WIDTH;
    scene.output.height = HEIGHT;
    let mut app = Viewer {
        start_camera: scene.camera,
        prepared: Prepared::new(scene)?,
        renderer: Renderer::new(0)?,
        clock: Instant::now(),
        window: None,
        failure: None,
    };
    EventLoop::new()?.run_app(&mut app)?;
    match app.failure {
        Some(e) => Err(e),
        None => Ok(()),
    }
}

struct Viewer {
    prepared: Prepared,
    renderer: Renderer,
    start_camera: Camera,
    clock: Instant,
    /// The window and its surface, once the event loop has started.
    window: Option<(Rc<Window>, Surface)>,
    /// Why the viewer stopped, if it failed.
    failure: Option<Box<dyn std::error::Error>>,
}

impl ApplicationHandler for Viewer {
    fn resumed(&mut self, event_loop: &ActiveEventLoop) {
        if self.window.is_some() {
            return;
        }
        let attrs = Window::default_attributes()
            .with_title("machband viewer")
            .with_inner_size(PhysicalSize::new(WIDTH, HEIGHT));
        let opened = event_loop
            .create_window(attrs)
            .map_err(Into::into)
            .and_then(|w| {
                let w = Rc::new(w);
                let context = softbuffer::Context::new(w.clone())?;
                Ok((w.clone(), softbuffer::Surface::new(&context, w)?))
            });
        match opened {
            Ok(pair) => self.window = Some(pair),
            Err(e) => self.fail(event_loop, e),
        }
    }

    fn window_event(&mut self, event_loop: &ActiveEventLoop, _: WindowId, event: WindowEvent) {
        match event {
            WindowEvent::CloseRequested => event_loop.exit(),
            WindowEvent::RedrawRequested => {
                if let Err(e) = self.draw() {
                    self.fail(event_loop, e);
                }
            }
            _ => {}
        }
    }

    fn about_to_wait(&mut self, _: &ActiveEventLoop) {
        if let Some((window, _)) = &self.window {
            window.request_redraw();
        }
    }
}

impl Viewer {
    fn fail(&mut self, event_loop: &ActiveEventLoop, e: Box<dyn std::error::Error>) {
        self.failure = Some(e);
        event_loop.exit();
    }

    /// The camera `seconds` into the turn: the scene's, turned about the vertical axis
    /// through its target.
    fn camera_at(&self, seconds: f64) -> Camera {
        let c = self.start_camera;
        let d = c.eye - c.target;
        let a = std::f64::consts::TAU * seconds / TURN_SECONDS;
        let (s, k) = a.sin_cos();
        Camera {
            eye: c.target + DVec3::new(d.x * k + d.z * s, d.y, d.z * k - d.x * s),
            ..c
        }
    }

    /// One frame: move the camera, render into the window's buffer, draw the time, show.
    fn draw(&mut self) -> Result<(), Box<dyn std::error::Error>> {
        let camera = self.camera_at(self.clock.elapsed().as_secs_f64());
        let Some((window, surface)) = &mut self.window else {
            return Ok(());
        };
        let size = window.inner_size();
        let (Some(ww), Some(wh)) = (NonZeroU32::new(size.width), NonZeroU32::new(size.height))
        else {
            return Ok(()); // minimised
        };
        surface.resize(ww, wh)?;
        let (ww, wh) = (ww.get(), wh.get());
        let mut buffer = surface.buffer_mut()?;
        self.prepared.set_camera(camera)?;

        buffer.fill(0); // black around a frame smaller than the window
        // The part of the frame that fits the window, centred both ways.
        let (fw, fh) = (WIDTH.min(ww), HEIGHT.min(wh));
        let (fx, fy) = ((WIDTH - fw) / 2, (HEIGHT - fh) / 2);
        let (ox, oy) = ((ww - fw) / 2, (wh - fh) / 2);
        let stride = ww as usize * 4;
        let bytes: &mut [u8] = bytemuck::cast_slice_mut(&mut buffer[..]);
        let into = &mut bytes[oy as usize * stride + ox as usize * 4..];
        let layout = PixelLayout {
            width: fw,
            height: fh,
            stride,
        };
        let encoding = self.prepared.scene().output.encoding;
        let region = Region::new(fx, fy, fx + fw, fy + fh, WIDTH, HEIGHT)?;
        let t = Instant::now();
        let dest = Dest::bgra8(into, layout, encoding).region(region);
        self.renderer.render(&self.prepared, dest)?;
        let ms = t.elapsed().as_secs_f64() * 1e3;
        // softbuffer wants the top byte of each pixel 0; the renderer wrote alpha 255.
        buffer.iter_mut().for_each(|p| *p &= 0x00ff_ffff);
        text::draw(&mut buffer, ww, wh, 12, 12, &format!("{ms:.1} ms"));
        window.pre_present_notify();
        buffer.present()?;
        Ok(())
    }
}

/// A tiny built-in font: digits, '.', 'm', 's' and space, 3 or 5 pixels wide and 5
/// high, drawn at 3x in white on a dark box.
mod text {
    /// Pixels of each drawn font pixel.
    const SCALE: u32 = 3;

    /// The glyph of `c`: its width and rows (bit `width - 1 - x` is pixel x).
    fn glyph(c: char) -> (u32, [u8; 5]) {
        match c {
            '0' => (3, [0b111, 0b101, 0b101, 0b101, 0b111]),
            '1' => (3, [0b010, 0b110, 0b010, 0b010, 0b111]),
            '2' => (3, [0b111, 0b001, 0b111, 0b100, 0b111]),
            '3' => (3, [0b111, 0b001, 0b111, 0b001, 0b111]),
            '4' => (3, [0b101, 0b101, 0b111, 0b001, 0b001]),
            '5' => (3, [0b111, 0b100, 0b111, 0b001, 0b111]),
            '6' => (3, [0b111, 0b100, 0b111, 0b101, 0b111]),
            '7' => (3, [0b111, 0b001, 0b010, 0b010, 0b010]),
            '8' => (3, [0b111, 0b101, 0b111, 0b101, 0b111]),
            '9' => (3, [0b111, 0b101, 0b111, 0b001, 0b111]),
            '.' => (1, [0, 0, 0, 0, 1]),
            'm' => (5, [0, 0, 0b11110, 0b10101, 0b10101]),
            's' => (3, [0, 0b111, 0b110, 0b011, 0b111]),
            _ => (2, [0; 5]),
        }
    }

    /// Draws `s` with its top left at (x, y) into `w` x `h` pixels (0RGB u32s),
    /// clipped to them.
    pub fn draw(px: &mut [u32], w: u32, h: u32, x: u32, y: u32, s: &str) {
        let text_w: u32 = s.chars().map(|c| (glyph(c).0 + 1) * SCALE).sum();
        let pad = SCALE * 2;
        rect(
            px,
            w,
            h,
            (x, y),
            (text_w + 2 * pad, 5 * SCALE + 2 * pad),
            0x0010_1010,
        );
        let mut cx = x + pad;
        for c in s.chars() {
            let (gw, rows) = glyph(c);
            for (gy, row) in rows.iter().enumerate() {
                for gx in 0..gw {
                    if row >> (gw - 1 - gx) & 1 == 1 {
                        let at = (cx + gx * SCALE, y + pad + gy as u32 * SCALE);
                        rect(px, w, h, at, (SCALE, SCALE), 0x00ff_ffff);
                    }
                }
            }
            cx += (gw + 1) * SCALE;
        }
    }

    /// Fills the rectangle at `(x, y)` of size `(rw, rh)`, clipped to the buffer.
    fn rect(px: &mut [u32], w: u32, h: u32, (x, y): (u32, u32), (rw, rh): (u32, u32), c: u32) {
        for yy in y.min(h)..(y + rh).min(h) {
            let row = (yy * w) as usize;
            px[row + x.min(w) as usize..row + (x + rw).min(w) as usize].fill(c);
        }
    }
}
