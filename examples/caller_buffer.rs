//! Rendering into a buffer the program owns: the default scene into BGRA8 rows with a
//! padded stride (what a window surface or a video frame often is), then the same into
//! linear f32. `cargo run --release --example caller_buffer`
use machband::{Dest, PixelLayout, Prepared, Renderer, Scene};

fn main() -> machband::Result<()> {
    let mut scene = Scene::default_scene()?;
    scene.output.width = 320;
    scene.output.height = 180;
    let encoding = scene.output.encoding;
    let prepared = Prepared::new(scene)?;
    let mut renderer = Renderer::new(0)?;

    // 8-bit BGRA, each row padded to a multiple of 256 bytes.
    let stride = (320 * 4usize).next_multiple_of(256);
    let layout = PixelLayout {
        width: 320,
        height: 180,
        stride,
    };
    let mut bytes = vec![0u8; stride * 180];
    renderer.render(&prepared, Dest::bgra8(&mut bytes, layout, encoding))?;
    let centre = &bytes[90 * stride + 160 * 4..][..4];
    println!("BGRA8, stride {stride}: centre pixel {centre:?}");

    // Linear RGBA f32, packed.
    let mut floats = vec![0f32; 320 * 180 * 4];
    let layout = PixelLayout::packed(320, 180, 16);
    renderer.render(&prepared, Dest::linear(&mut floats, layout))?;
    let centre = &floats[(90 * 320 + 160) * 4..][..4];
    println!("linear f32: centre pixel {centre:?}");
    Ok(())
}
