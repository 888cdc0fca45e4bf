//! The fast renderer's two targets agree: rendering into RGBA8 (the encoding done per
//! 8-pixel group as tiles are stored) gives exactly the bytes of the linear f32 image
//! encoded afterwards by the format's rule, for every scene of the project in each
//! shading mode, at 1 and 4 samples, in both encodings. This is what lets a PNG be
//! rendered straight into bytes (`Renderer::render_rgba8`) with the same result.

use crate::common;

use machband::scene::{Encoding, Scene, Shading};
use machband::{Dest, Image, PixelLayout, Prepared, Renderer};

#[test]
fn rgba8_target_is_the_linear_image_encoded_by_the_rule() {
    let mut r = Renderer::new(2).expect("pool");
    let mut renders = 0;
    for path in common::scene_files() {
        let base = Scene::load(&path).expect("scene loads");
        for shading in [Shading::Flat, Shading::Gouraud, Shading::Phong] {
            for samples in [1, 4] {
                for encoding in [Encoding::Direct, Encoding::Srgb] {
                    let mut scene = base.clone();
                    scene.render.shading = shading;
                    scene.output.samples = samples;
                    scene.output.encoding = encoding;
                    let k = (scene.output.width / 240).max(1);
                    scene.output.width = (scene.output.width / k).max(1);
                    scene.output.height = (scene.output.height / k).max(1);
                    let p = Prepared::new(scene.clone()).expect("prepares");
                    let (w, h) = (scene.output.width, scene.output.height);
                    let mut image = Image::default();
                    r.render(&p, Dest::linear_image(&mut image))
                        .expect("renders");
                    let mut got = vec![0u8; (w * h) as usize * 4];
                    let layout = PixelLayout::packed(w, h, 4);
                    r.render(&p, Dest::rgba8(&mut got, layout, encoding))
                        .expect("renders");
                    let want = common::encode_rgba8(&image, encoding);
                    let diff =
                        common::compare_rgba8(&want, &got, scene.output.width, scene.output.height);
                    assert_eq!(
                        diff.count,
                        0,
                        "{} {shading:?} {samples} spp {encoding:?}: {diff:?}",
                        path.display()
                    );
                    renders += 1;
                }
            }
        }
    }
    assert!(renders >= 100, "only {renders} renders compared");
}
