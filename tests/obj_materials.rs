//! OBJ materials (`mtllib` / `usemtl` with an MTL file): scene files naming small OBJ and
//! MTL files written to a temp dir; checks the mapping of Ka, Kd, Ks, Ns, Ke onto the
//! scene's materials per run of faces, that a `[[mesh]]` naming a `material` keeps it,
//! and that bad input names the file and line.

use std::path::{Path, PathBuf};

use glam::DVec3;
use machband::{Error, Scene};

fn tempdir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("machband-mtl-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    dir
}

fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).expect("write a temp file");
    p
}

const MTL: &str = "# two materials\nnewmtl red\nKa 0.1 0 0\nKd 0.8 0.1 0.1\nKs 0.5 0.5 0.5\nNs 40\n\
                   illum 2\nmap_Kd ignored.png\nnewmtl glow\nKd 0.2\nKe 1 0.5 0.25\n";

/// Two triangles before any usemtl, one quad (two triangles) of red, one of glow, one of
/// red again.
const OBJ: &str = "mtllib two.mtl\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\n\
                   f 1 2 3\nf 1 3 4\nusemtl red\nf 1 2 3 4\nusemtl glow\nf 1 2 3\nusemtl red\nf 1 3 4\n";

fn scene(dir: &Path, mesh_extra: &str) -> machband::Result<Scene> {
    let text = format!("format = 1\n[[mesh]]\nobj = \"m.obj\"\n{mesh_extra}\n");
    Scene::from_str(&text, &dir.join("scene.toml"), dir)
}

#[test]
fn usemtl_runs_become_meshes_with_the_mtl_materials() {
    let dir = tempdir("runs");
    write(&dir, "two.mtl", MTL);
    write(&dir, "m.obj", OBJ);
    let s = scene(&dir, "").expect("scene");
    // Runs in submission order: none (2 triangles), red (2), glow (1), red (1).
    let runs: Vec<(usize, &str)> = s
        .meshes
        .iter()
        .map(|m| {
            (
                m.triangles.len(),
                s.materials[m.material as usize].name.as_str(),
            )
        })
        .collect();
    assert_eq!(
        runs,
        [(2, "default"), (2, "red"), (1, "glow"), (1, "red")],
        "meshes and their materials"
    );
    let red = &s.materials[s.meshes[1].material as usize];
    assert_eq!(red.ambient, DVec3::new(0.1, 0.0, 0.0));
    assert_eq!(red.diffuse, DVec3::new(0.8, 0.1, 0.1));
    assert_eq!(red.specular, DVec3::splat(0.5));
    assert_eq!(red.shininess, DVec3::splat(40.0));
    assert_eq!(red.emission, DVec3::ZERO);
    let glow = &s.materials[s.meshes[2].material as usize];
    assert_eq!(glow.diffuse, DVec3::splat(0.2), "one value: all channels");
    assert_eq!(glow.emission, DVec3::new(1.0, 0.5, 0.25));
    assert_eq!(
        glow.ambient,
        DVec3::splat(0.2),
        "unset keys: the format's default"
    );
    assert_eq!(s.meshes[1].back_material, s.meshes[1].material);
    // Each part holds only the vertices it uses, in the world positions of the file.
    assert_eq!(s.meshes[2].positions.len(), 3);
    assert_eq!(s.meshes[2].triangles, [[0, 1, 2]]);
    assert_eq!(s.triangle_count(), 6);
}

#[test]
fn a_scene_material_wins_over_the_files() {
    let dir = tempdir("wins");
    write(&dir, "two.mtl", MTL);
    write(&dir, "m.obj", OBJ);
    let text = "format = 1\n[[material]]\nname = \"blue\"\ndiffuse = [0.0, 0.0, 1.0]\n\
                [[mesh]]\nobj = \"m.obj\"\nmaterial = \"blue\"\n";
    let s = Scene::from_str(text, &dir.join("scene.toml"), &dir).expect("scene");
    assert_eq!(s.meshes.len(), 1);
    assert_eq!(s.meshes[0].triangles.len(), 6);
    assert_eq!(s.materials[s.meshes[0].material as usize].name, "blue");
    assert_eq!(s.materials.len(), 2, "no file material added");
}

#[test]
fn bad_materials_name_file_and_line() {
    let dir = tempdir("errors");
    let quad = "v 0 0 0\nv 1 0 0\nv 1 1 0\n";
    // (MTL text or None, OBJ text, file named, line, message part)
    let cases: &[(Option<&str>, &str, &str, usize, &str)] = &[
        (None, "mtllib\n", "m.obj", 1, "expected a file name"),
        (
            Some("Kd 1 1 1\n"),
            "mtllib x.mtl\nusemtl a\n",
            "x.mtl",
            1,
            "before any newmtl",
        ),
        (
            Some("newmtl a\nKd 1 nan 1\n"),
            "mtllib x.mtl\nusemtl a\n",
            "x.mtl",
            2,
            "not finite",
        ),
        (
            Some("newmtl a\n\nKs 1 1\n"),
            "mtllib x.mtl\nusemtl a\n",
            "x.mtl",
            3,
            "expected 3 values",
        ),
        (
            Some("newmtl a\nNs -1\n"),
            "mtllib x.mtl\nusemtl a\n",
            "x.mtl",
            2,
            "0 ..= 10000",
        ),
        (
            Some("newmtl a\nKe one 0 0\n"),
            "mtllib x.mtl\nusemtl a\n",
            "x.mtl",
            2,
            "not a number",
        ),
        (
            Some("newmtl a\nnewmtl a\n"),
            "mtllib x.mtl\nusemtl a\n",
            "x.mtl",
            2,
            "defined twice",
        ),
        (
            Some("newmtl\n"),
            "mtllib x.mtl\nusemtl a\n",
            "x.mtl",
            1,
            "expected a material name",
        ),
    ];
    for (k, (mtl, obj, file, line, needle)) in cases.iter().enumerate() {
        let case = dir.join(format!("case{k}"));
        std::fs::create_dir_all(&case).expect("case dir");
        if let Some(mtl) = mtl {
            write(&case, "x.mtl", mtl);
        }
        write(&case, "m.obj", &format!("{quad}{obj}"));
        let obj_line = |l: usize| if *file == "m.obj" { l + 3 } else { l };
        match scene(&case, "") {
            Err(Error::Mesh {
                file: f,
                line: l,
                message,
            }) => {
                assert!(
                    f.ends_with(file) && l == obj_line(*line) && message.contains(needle),
                    "case {k}: got {}:{l}: {message}; want {file}:{} containing {needle:?}",
                    f.display(),
                    obj_line(*line)
                );
            }
            other => panic!("case {k}: expected a mesh error, got {other:?}"),
        }
    }
}

/// The command line loads every scene through `Animated` (frames of an animation): its
/// scene must have the file's materials as `Scene::from_str` gives them, and a frame that
/// moves the mesh keeps them, on the moved positions.
#[test]
fn animated_scenes_keep_the_files_materials_in_every_frame() {
    let dir = tempdir("animated");
    write(&dir, "two.mtl", MTL);
    write(&dir, "m.obj", OBJ);
    let still = scene(&dir, "").expect("scene");
    let text = "format = 1\n[[mesh]]\nobj = \"m.obj\"\n[animation]\nframes = 3\n\
                [[animation.key]]\nframe = 1\nmesh = [{ index = 0, translate = [0.0, 0.0, 0.0] }]\n\
                [[animation.key]]\nframe = 3\nmesh = [{ index = 0, translate = [2.0, 0.0, 0.0] }]\n";
    let anim = machband::scene::Animated::from_str(text, &dir.join("anim.toml"), &dir)
        .expect("animated scene");
    let names = |s: &Scene| -> Vec<(usize, String)> {
        s.meshes
            .iter()
            .map(|m| {
                (
                    m.triangles.len(),
                    s.materials[m.material as usize].name.clone(),
                )
            })
            .collect()
    };
    assert_eq!(
        names(&anim.scene),
        names(&still),
        "the animated loader's meshes"
    );
    assert_eq!(
        format!("{:?}", anim.scene.materials),
        format!("{:?}", still.materials)
    );
    let last = anim.frame(3).expect("frame 3");
    assert_eq!(names(&last), names(&still), "frame 3's meshes");
    for (moved, first) in last.meshes.iter().zip(&still.meshes) {
        for (p, q) in moved.positions.iter().zip(&first.positions) {
            assert_eq!(
                *p,
                *q + DVec3::new(2.0, 0.0, 0.0),
                "frame 3 moves every part"
            );
        }
    }
}
