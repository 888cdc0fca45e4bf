//! Frame-sized buffers: takes a size, gives the buffer or a clear error, never an abort.
//!
//! Two things can end a process that asks for a 32768 x 32768 frame: an allocation that
//! fails (Rust aborts unless it was asked for with `try_reserve`), and, on a system that
//! overcommits memory (Linux), allocations that succeed and are then killed while their
//! pages are touched. So every buffer whose size grows with the frame is reserved
//! fallibly ([`alloc`]), and a frame whose buffers together exceed 7/8 of the memory the
//! system reports available ([`check`]: `MemAvailable` of `/proc/meminfo`; unknown
//! elsewhere, where only allocation failure is caught) is refused before anything is
//! allocated.

use crate::{Error, Result};

/// The memory the system reports available now, in bytes (Linux: `MemAvailable`), or
/// `None` where it cannot tell.
pub fn available() -> Option<u64> {
    let text = std::fs::read_to_string("/proc/meminfo").ok()?;
    let line = text.lines().find(|l| l.starts_with("MemAvailable:"))?;
    let kib: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    kib.checked_mul(1024)
}

/// An error when `bytes` (the sum of the buffers `what` is about to allocate) exceed 7/8
/// of the memory available (the rest of the render and other programs need some too).
pub fn check(bytes: u128, what: &str) -> Result<()> {
    match available() {
        Some(avail) if bytes > u128::from(avail) / 8 * 7 => Err(Error::OutOfMemory {
            what: what.to_owned(),
            bytes,
            available: Some(u128::from(avail)),
        }),
        _ => Ok(()),
    }
}

/// The error of an allocation of `n` values of `T` for `what` that failed.
fn allocation_failed<T>(n: usize, what: &str) -> Error {
    Error::OutOfMemory {
        what: what.to_owned(),
        bytes: bytes_of::<T>(n),
        available: None,
    }
}

/// The bytes of `n` values of `T`.
pub fn bytes_of<T>(n: usize) -> u128 {
    n as u128 * std::mem::size_of::<T>() as u128
}

/// An empty buffer with room for `n` values, or a clear error (naming `what`) where the
/// memory is not there.
pub fn with_capacity<T>(n: usize, what: &str) -> Result<Vec<T>> {
    let mut b = Vec::new();
    b.try_reserve_exact(n)
        .map_err(|_| allocation_failed::<T>(n, what))?;
    Ok(b)
}

/// A buffer of `n` copies of `v`, or a clear error (naming `what`) where the memory is not
/// there.
pub fn alloc<T: Clone>(n: usize, v: T, what: &str) -> Result<Vec<T>> {
    let mut b = with_capacity(n, what)?;
    b.resize(n, v);
    Ok(b)
}

/// Types whose all-zero bytes are a valid value: the numbers and arrays of numbers that
/// frame buffers hold.
///
/// # Safety
/// An implementor must be valid with every byte zero (no references, no niches).
pub unsafe trait Zeroable: Copy {}

// SAFETY: zero bytes are 0 (integers) and +0.0 (floats).
unsafe impl Zeroable for u8 {}
// SAFETY: as above.
unsafe impl Zeroable for u32 {}
// SAFETY: as above.
unsafe impl Zeroable for f32 {}
// SAFETY: an array of zero-valid values is zero-valid.
unsafe impl<T: Zeroable, const N: usize> Zeroable for [T; N] {}

/// A buffer of `n` zeros, or a clear error (naming `what`) where the memory is not there.
///
/// The memory comes zeroed from the allocator (for a large buffer: fresh pages, zeroed by
/// the system when first touched), so a frame is not written once by a serial fill before
/// the render threads write it again: a 15360 x 8640 linear frame (2 GiB) took 0.7 s to
/// fill on one thread, about a fifth of a 4-sample render of the default scene.
pub fn zeroed<T: Zeroable>(n: usize, what: &str) -> Result<Vec<T>> {
    let size = std::mem::size_of::<T>();
    let too_big = || allocation_failed::<T>(n, what);
    if n == 0 || size == 0 {
        // SAFETY: zero bytes are a valid T (`Zeroable`).
        return alloc(n, unsafe { std::mem::zeroed::<T>() }, what);
    }
    let layout = std::alloc::Layout::array::<T>(n).map_err(|_| too_big())?;
    // SAFETY: the layout's size is non-zero (n > 0 and T is not zero-sized, checked above).
    let ptr = unsafe { std::alloc::alloc_zeroed(layout) }.cast::<T>();
    if ptr.is_null() {
        return Err(too_big());
    }
    // SAFETY: `ptr` comes from the global allocator with the layout of [T; n] (T's
    // alignment, n * size_of::<T>() bytes), which is what a Vec of capacity n holds, and
    // all n values are initialised: every byte is zero, a valid T (`Zeroable`).
    Ok(unsafe { Vec::from_raw_parts(ptr, n, n) })
}
