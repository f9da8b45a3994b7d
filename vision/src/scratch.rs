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
//! taken from a small per-thread pool when one is there; `give_*` returns a
//! buffer to the pool. Contents never carry over (every take overwrites
//! every element), so results do not depend on what ran before on the
//! thread, and threads never share buffers.
//!
//! Does not: bound the memory of a thread beyond [`POOL_SIZE`] buffers per
//! element type, pool small buffers (below [`MIN_POOLED`] elements the
//! allocator's own free lists are as fast), or shrink buffers.

use std::cell::RefCell;

/// Buffers kept per thread and element type.
pub const POOL_SIZE: usize = 8;

/// Buffers shorter than this many elements are not kept.
pub const MIN_POOLED: usize = 16 * 1024;

thread_local! {
    static F32: RefCell<Vec<Vec<f32>>> = const { RefCell::new(Vec::new()) };
    static U8: RefCell<Vec<Vec<u8>>> = const { RefCell::new(Vec::new()) };
    static U32: RefCell<Vec<Vec<u32>>> = const { RefCell::new(Vec::new()) };
}

fn take<T: Copy>(
    pool: &'static std::thread::LocalKey<RefCell<Vec<Vec<T>>>>,
    len: usize,
    value: T,
) -> Vec<T> {
    if len < MIN_POOLED {
        return vec![value; len];
    }
    let mut v = pool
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

fn give<T>(pool: &'static std::thread::LocalKey<RefCell<Vec<Vec<T>>>>, v: Vec<T>) {
    if v.capacity() < MIN_POOLED {
        return;
    }
    // A thread being torn down simply drops the buffer.
    let _ = pool.try_with(|p| {
        let mut p = p.borrow_mut();
        if p.len() < POOL_SIZE {
            p.push(v);
        }
    });
}

/// `vec![value; len]` of `f32`, from the pool when possible.
pub fn f32_filled(len: usize, value: f32) -> Vec<f32> {
    take(&F32, len, value)
}

/// `vec![value; len]` of `u8`, from the pool when possible.
pub fn u8_filled(len: usize, value: u8) -> Vec<u8> {
    take(&U8, len, value)
}

/// `vec![value; len]` of `u32`, from the pool when possible.
pub fn u32_filled(len: usize, value: u32) -> Vec<u32> {
    take(&U32, len, value)
}

/// Returns a `u32` buffer to this thread's pool.
pub fn give_u32(v: Vec<u32>) {
    give(&U32, v)
}

/// Returns an `f32` buffer to this thread's pool.
pub fn give_f32(v: Vec<f32>) {
    give(&F32, v)
}

/// Returns a `u8` buffer to this thread's pool.
pub fn give_u8(v: Vec<u8>) {
    give(&U8, v)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn taken_buffers_are_filled_whatever_was_given_back() {
        for len in [0, 10, MIN_POOLED, 3 * MIN_POOLED] {
            let mut a = f32_filled(len, 0.0);
            a.iter_mut().for_each(|v| *v = 7.0);
            give_f32(a);
            let b = f32_filled(len + 5, 0.5);
            assert_eq!(b.len(), len + 5);
            assert!(b.iter().all(|&v| v == 0.5));
            let mut c = u8_filled(len, 1);
            c.iter_mut().for_each(|v| *v = 9);
            give_u8(c);
            let d = u8_filled(len / 2, 0);
            assert_eq!(d.len(), len / 2);
            assert!(d.iter().all(|&v| v == 0));
        }
    }

    #[test]
    fn the_pool_reuses_and_stays_bounded() {
        let a = f32_filled(MIN_POOLED, 0.0);
        let ptr = a.as_ptr();
        give_f32(a);
        let b = f32_filled(MIN_POOLED, 0.0);
        assert_eq!(b.as_ptr(), ptr, "a given-back buffer is taken again");
        for _ in 0..3 * POOL_SIZE {
            give_f32(vec![0.0; MIN_POOLED]);
        }
        assert_eq!(F32.with(|p| p.borrow().len()), POOL_SIZE);
        drop(b);
    }
}
