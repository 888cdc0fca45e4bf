//! What can be shared between threads, checked at compile time (this file fails to build
//! if a change takes it away): a `Scene` and a `Prepared` scene are `Send + Sync`, so
//! renderers on several threads can draw one prepared scene; a `Renderer` is `Send`;
//! errors are `Send + Sync + 'static` (they go into `Box<dyn Error + Send + Sync>`).

use machband::{Error, Frame, Image, Prepared, Renderer, Rgba8Image, Scene};

fn send_sync<T: Send + Sync>() {}
fn send<T: Send>() {}

#[test]
fn scenes_and_prepared_scenes_are_send_and_sync() {
    send_sync::<Scene>();
    send_sync::<Prepared>();
    send_sync::<Image>();
    send_sync::<Rgba8Image>();
    send_sync::<Frame>();
    send_sync::<Error>();
    send::<Renderer>();
}

#[test]
fn renderers_on_two_threads_draw_one_prepared_scene() {
    let mut scene = Scene::default_scene().expect("scene");
    scene.output.width = 64;
    scene.output.height = 48;
    let prepared = Prepared::new(scene.clone()).expect("prepare");
    let frames: Vec<Vec<[u8; 4]>> = std::thread::scope(|s| {
        let jobs: Vec<_> = (0..2)
            .map(|_| {
                s.spawn(|| {
                    let mut r = Renderer::new(1).expect("pool");
                    let mut image = machband::Rgba8Image::default();
                    r.render(&prepared, machband::Dest::image(&mut image))
                        .expect("frame");
                    image.pixels
                })
            })
            .collect();
        jobs.into_iter()
            .map(|j| j.join().expect("thread"))
            .collect()
    });
    assert_eq!(frames[0], frames[1]);
}
