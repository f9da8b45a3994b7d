//! Reused working buffers: every stage of a frame needs a few image-sized
//! `f32` and `u8` planes, and allocating them fresh for every frame costs
//! more than the arithmetic on them. Freshly allocated blocks of this size
//! come from the operating system as untouched pages (the C allocator
//! serves large blocks by `mmap` and returns them on free), so every frame
//! paid a page fault and a kernel page clear for each 4 KiB of every plane:
//! about 1500 faults per 640×480 frame.
//!
//! Pooled are the image-sized planes of the band-pass, of Canny and of the
//! masks, and the auto mask's colour sums. Buffers above the allocator's
//! `mmap` threshold that are not pooled still cost page faults once that
//! threshold has stayed low (it rises only when a large `mmap`ed block is
//! freed); the ones left fresh (the auto mask's per-block vectors and box
//! sums, the erosion's window buffers, the track detector's planes) are
//! small or rare enough that a frame now takes about 22 faults, against
//! about 1500 before.
//!
//! Input: a length and a fill value. Output: a `Vec` of that length with
//! every element set to the value, exactly as `vec![value; len]` gives it,
//! taken from a small per-thread pool when one is there; `give` returns a
//! buffer to the pool. Contents never carry over (every take overwrites
//! every element), so results do not depend on what ran before on the
//! thread, and threads never share buffers.
//!
//! Does not: bound the memory of a thread beyond [`POOL_SIZE`] buffers per
//! element type, pool small buffers (below [`MIN_POOLED`] elements the
//! allocator's own free lists are as fast), or shrink buffers.

use std::cell::RefCell;
use std::thread::LocalKey;

/// Buffers kept per thread and element type.
pub const POOL_SIZE: usize = 8;

/// Buffers shorter than this many elements are not kept.
pub const MIN_POOLED: usize = 16 * 1024;

/// An element type with a pool of its own on every thread.
pub trait Pooled: Copy + 'static {
    /// This thread's pool of buffers of `Self`.
    fn pool() -> &'static LocalKey<RefCell<Vec<Vec<Self>>>>;
}

macro_rules! pooled {
    ($($t:ty),*) => {$(
        impl Pooled for $t {
            fn pool() -> &'static LocalKey<RefCell<Vec<Vec<$t>>>> {
                thread_local! {
                    static POOL: RefCell<Vec<Vec<$t>>> = const { RefCell::new(Vec::new()) };
                }
                &POOL
            }
        }
    )*};
}
pooled!(f32, u8, u32);

/// `vec![value; len]`, from this thread's pool when possible.
pub fn filled<T: Pooled>(len: usize, value: T) -> Vec<T> {
    if len < MIN_POOLED {
        return vec![value; len];
    }
    let mut v = T::pool()
        .try_with(|p| {
            let mut p = p.borrow_mut();
            // The smallest pooled buffer that holds `len`, else the largest.
            let best = (0..p.len())
                .filter(|&i| p[i].capacity() >= len)
                .min_by_key(|&i| p[i].capacity())
                .or_else(|| (0..p.len()).max_by_key(|&i| p[i].capacity()));
            best.map(|i| p.swap_remove(i))
        })
        .ok()
        .flatten()
        .unwrap_or_default();
    v.clear();
    v.resize(len, value);
    v
}

/// Returns a buffer to this thread's pool.
pub fn give<T: Pooled>(v: Vec<T>) {
    if v.capacity() < MIN_POOLED {
        return;
    }
    // A thread being torn down simply drops the buffer.
    let _ = T::pool().try_with(|p| {
        let mut p = p.borrow_mut();
        if p.len() < POOL_SIZE {
            p.push(v);
        }
    });
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn taken_buffers_are_filled_whatever_was_given_back() {
        for len in [0, 10, MIN_POOLED, 3 * MIN_POOLED] {
            let mut a = filled(len, 0.0f32);
            a.iter_mut().for_each(|v| *v = 7.0);
            give(a);
            let b = filled(len + 5, 0.5f32);
            assert_eq!(b.len(), len + 5);
            assert!(b.iter().all(|&v| v == 0.5));
            let mut c = filled(len, 1u8);
            c.iter_mut().for_each(|v| *v = 9);
            give(c);
            let d = filled(len / 2, 0u8);
            assert_eq!(d.len(), len / 2);
            assert!(d.iter().all(|&v| v == 0));
        }
    }

    #[test]
    fn the_pool_reuses_and_stays_bounded() {
        let a = filled(MIN_POOLED, 0.0f32);
        let ptr = a.as_ptr();
        give(a);
        let b = filled(MIN_POOLED, 0.0f32);
        assert_eq!(b.as_ptr(), ptr, "a given-back buffer is taken again");
        for _ in 0..3 * POOL_SIZE {
            give(vec![0.0f32; MIN_POOLED]);
        }
        assert_eq!(f32::pool().with(|p| p.borrow().len()), POOL_SIZE);
        drop(b);
    }
}
