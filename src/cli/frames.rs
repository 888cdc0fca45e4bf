//! Frame ranges on the command line: `--frames SPEC` in the usual farm syntax (`7`,
//! `1-100`, `1-100x5` every 5th, `1,3,10-20`) and the `#` runs of an output name that
//! become the zero-padded frame number.

use std::path::{Path, PathBuf};

/// The frames of `spec`, in the order written, each once; an error naming the spec where
/// it is malformed, empty or leaves the scene's frames `1 ..= last`.
pub fn parse_frames(spec: &str, last: u32) -> Result<Vec<u32>, String> {
    let bad = |why: String| format!("--frames '{spec}': {why}");
    let mut out: Vec<u32> = Vec::new();
    for part in spec.split(',') {
        let part = part.trim();
        let (range, step) = match part.split_once('x') {
            Some((r, s)) => (r, Some(s)),
            None => (part, None),
        };
        let num = |t: &str| -> Result<u32, String> {
            t.trim()
                .parse::<u32>()
                .map_err(|_| bad(format!("'{part}' is not N, A-B or A-BxS (whole numbers)")))
        };
        let (a, b) = match range.split_once('-') {
            Some((a, b)) => (num(a)?, num(b)?),
            None if step.is_none() => (num(range)?, num(range)?),
            None => return Err(bad(format!("'{part}': a step needs a range A-BxS"))),
        };
        let step = step.map(num).transpose()?.unwrap_or(1);
        if a > b || step == 0 {
            return Err(bad(format!(
                "'{part}' is empty (expected A <= B and a step >= 1)"
            )));
        }
        for f in (a..=b).step_by(step as usize) {
            if !(1..=last).contains(&f) {
                return Err(bad(format!(
                    "frame {f} is outside the scene's frames 1-{last}"
                )));
            }
            if !out.contains(&f) {
                out.push(f);
            }
        }
    }
    Ok(out)
}

/// `path` with each run of `#` in its file name replaced by `frame`, zero-padded to the
/// run's length (longer numbers are written whole).
pub fn frame_path(path: &Path, frame: u32) -> PathBuf {
    let Some(name) = path.file_name().and_then(|n| n.to_str()) else {
        return path.to_path_buf();
    };
    let mut out = String::new();
    let mut run = 0;
    for c in name.chars().chain(std::iter::once('\0')) {
        if c == '#' {
            run += 1;
            continue;
        }
        if run > 0 {
            out += &format!("{frame:0run$}");
            run = 0;
        }
        if c != '\0' {
            out.push(c);
        }
    }
    path.with_file_name(out)
}

/// Whether the output name holds a frame number (`#`).
pub fn has_frame_number(path: &Path) -> bool {
    path.file_name()
        .and_then(|n| n.to_str())
        .is_some_and(|n| n.contains('#'))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn farm_frame_specs() {
        assert_eq!(parse_frames("7", 10), Ok(vec![7]));
        assert_eq!(parse_frames("1-4", 10), Ok(vec![1, 2, 3, 4]));
        assert_eq!(parse_frames("1-10x4", 10), Ok(vec![1, 5, 9]));
        assert_eq!(parse_frames("1,3, 5-6,3", 10), Ok(vec![1, 3, 5, 6]));
        for bad in [
            "", "x", "3-1", "1-5x0", "0", "11", "1-11", "a-b", "1x2", "1,,2", "-3",
        ] {
            let e = parse_frames(bad, 10).expect_err(bad);
            assert!(e.contains(&format!("'{bad}'")), "{e}");
        }
    }

    #[test]
    fn hash_runs_become_the_padded_frame_number() {
        let p = |s: &str, f| frame_path(Path::new(s), f).display().to_string();
        assert_eq!(p("out_####.png", 7), "out_0007.png");
        assert_eq!(p("dir#/f#.exr", 12), "dir#/f12.exr");
        assert_eq!(p("a##b###.png", 5), "a05b005.png");
        assert_eq!(p("plain.png", 5), "plain.png");
    }
}
