//! Regions of a frame: a half-open pixel rectangle `[x0, x1) x [y0, y1)` of a `width x
//! height` frame, and the split of a frame into `n` tiles (bands of rows) for renders
//! spread over several runs or machines.
//!
//! Takes a frame size and a rectangle or a tile index; gives a checked [`Region`], or an
//! [`Error::Invalid`] naming the value that is wrong. A region's pixels are the same bytes
//! as the same pixels of the whole frame (`Dest::region`), so tiles rendered
//! apart and put together give the whole frame's bytes.

use crate::{Error, Result};

/// The rows of a tile band start on multiples of this (the fast renderer's tile side), so
/// that no tile of the renderer is drawn by two bands, where the band count allows.
const BAND_ALIGN: u32 = 64;

/// A half-open rectangle of pixels of a frame, row 0 at the top.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct Region {
    /// Left edge (inclusive).
    pub x0: u32,
    /// Top edge (inclusive).
    pub y0: u32,
    /// Right edge (exclusive).
    pub x1: u32,
    /// Bottom edge (exclusive).
    pub y1: u32,
}

impl Region {
    /// The whole `width x height` frame.
    pub fn full(width: u32, height: u32) -> Region {
        Region {
            x0: 0,
            y0: 0,
            x1: width,
            y1: height,
        }
    }

    /// `[x0, x1) x [y0, y1)`, checked to be non-empty and inside a `width x height` frame.
    pub fn new(x0: u32, y0: u32, x1: u32, y1: u32, width: u32, height: u32) -> Result<Region> {
        let r = Region { x0, y0, x1, y1 };
        r.check(width, height)?;
        Ok(r)
    }

    /// Tile `index` (from 0) of `count` of a `width x height` frame: a band of rows, the
    /// bands in order from the top, together covering the frame exactly once. Band edges
    /// fall on multiples of 64 rows where the frame has at least `count` such rows.
    pub fn tile(index: u32, count: u32, width: u32, height: u32) -> Result<Region> {
        if count == 0 || index >= count {
            return Err(Error::Invalid(format!(
                "tile {index}/{count}: expected an index from 0 to N - 1 of N >= 1 tiles"
            )));
        }
        if count > height {
            return Err(Error::Invalid(format!(
                "tile {index}/{count}: {count} tiles of a frame {height} rows high (at most one per row)"
            )));
        }
        let bands = height.div_ceil(BAND_ALIGN);
        let edge = |i: u32| -> u32 {
            if count <= bands {
                (u64::from(bands) * u64::from(i) / u64::from(count)) as u32 * BAND_ALIGN
            } else {
                (u64::from(height) * u64::from(i) / u64::from(count)) as u32
            }
            .min(height)
        };
        Ok(Region {
            x0: 0,
            y0: edge(index),
            x1: width,
            y1: edge(index + 1),
        })
    }

    /// An error unless the region is non-empty and inside a `width x height` frame.
    pub fn check(&self, width: u32, height: u32) -> Result<()> {
        let Region { x0, y0, x1, y1 } = *self;
        if x0 >= x1 || y0 >= y1 {
            return Err(Error::Invalid(format!(
                "region {self}: empty (expected X0 < X1 and Y0 < Y1)"
            )));
        }
        if x1 > width || y1 > height {
            return Err(Error::Invalid(format!(
                "region {self}: outside the {width}x{height} frame"
            )));
        }
        Ok(())
    }

    /// Pixels per row.
    pub fn width(&self) -> u32 {
        self.x1 - self.x0
    }

    /// Rows.
    pub fn height(&self) -> u32 {
        self.y1 - self.y0
    }

    /// Pixels in the region.
    pub fn pixels(&self) -> usize {
        self.width() as usize * self.height() as usize
    }

    /// Whether the region is the whole `width x height` frame.
    pub fn is_full(&self, width: u32, height: u32) -> bool {
        *self == Region::full(width, height)
    }
}

/// `X0,Y0,X1,Y1`, the form `--region` takes.
impl std::fmt::Display for Region {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{},{},{},{}", self.x0, self.y0, self.x1, self.y1)
    }
}

/// Parses `X0,Y0,X1,Y1` (unchecked against a frame: see [`Region::check`]).
impl std::str::FromStr for Region {
    type Err = Error;

    fn from_str(text: &str) -> Result<Region> {
        let v: Vec<Option<u32>> = text.split(',').map(|p| p.trim().parse().ok()).collect();
        match v[..] {
            [Some(x0), Some(y0), Some(x1), Some(y1)] => Ok(Region { x0, y0, x1, y1 }),
            _ => Err(Error::Invalid(format!(
                "region '{text}': expected X0,Y0,X1,Y1 (four whole numbers of pixels)"
            ))),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tiles_cover_the_frame_exactly_once_in_order() {
        for (w, h) in [(1, 1), (7, 5), (320, 240), (100, 1000), (33, 64), (5, 129)] {
            for n in 1..=h.min(40) {
                let mut next = 0;
                for i in 0..n {
                    let t = Region::tile(i, n, w, h).expect("tile");
                    assert_eq!((t.x0, t.x1, t.y0), (0, w, next), "{w}x{h} tile {i}/{n}");
                    assert!(t.y1 > t.y0, "{w}x{h} tile {i}/{n} is empty: {t}");
                    t.check(w, h).expect("inside");
                    next = t.y1;
                }
                assert_eq!(next, h, "{w}x{h} in {n} tiles ends at row {next}");
            }
        }
    }

    #[test]
    fn bad_regions_and_tiles_are_errors_naming_the_value() {
        for (r, what) in [
            (Region::new(5, 0, 5, 10, 10, 10), "empty"),
            (Region::new(0, 0, 11, 10, 10, 10), "outside"),
            (Region::tile(3, 3, 10, 10), "index"),
            (Region::tile(0, 0, 10, 10), "index"),
            (Region::tile(0, 11, 10, 10), "rows"),
        ] {
            let e = r.expect_err(what).to_string();
            assert!(e.contains(what), "{e}");
        }
        assert!("1,2,3".parse::<Region>().is_err());
        assert!("1,2,3,x".parse::<Region>().is_err());
        assert_eq!(
            "1,2,3,4".parse::<Region>().expect("region"),
            Region {
                x0: 1,
                y0: 2,
                x1: 3,
                y1: 4
            }
        );
    }
}
