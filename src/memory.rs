//! The process's allocator: large buffers (a volume's samples, its coefficients, the
//! per-sample grids of a surface) are mapped directly and advised onto transparent huge
//! pages, everything else goes to the system allocator. A job fills hundreds of megabytes
//! of fresh memory once; in 4 KiB pages a quarter of a 256³ job's time went to page
//! faults, in 2 MiB pages there are 512 times fewer. Where the kernel gives no huge pages
//! (THP off) the advice is ignored and the mapping behaves like malloc's own.

use std::alloc::{GlobalAlloc, Layout, System};

/// The huge page size of x86-64 and of most aarch64 kernels.
const HUGE_PAGE: usize = 2 << 20;
/// Allocations from this size on are mapped and advised; smaller ones would waste much of
/// their last huge page.
const THRESHOLD: usize = 4 << 20;

/// The allocator (`#[global_allocator]` in the binary).
pub struct HugePageAlloc;

/// Whether an allocation of this layout is mapped by `HugePageAlloc`.
fn mapped(size: usize, align: usize) -> bool {
    cfg!(target_os = "linux") && size >= THRESHOLD && align <= HUGE_PAGE
}

fn round_up(size: usize) -> usize {
    size.div_ceil(HUGE_PAGE) * HUGE_PAGE
}

#[cfg(target_os = "linux")]
mod os {
    use super::{round_up, HUGE_PAGE};

    /// A zeroed mapping of `size` bytes on a huge-page boundary, advised onto huge pages;
    /// null when the system has no memory for it.
    pub unsafe fn map(size: usize) -> *mut u8 {
        let len = round_up(size);
        // One huge page more than needed, so an aligned start lies inside; the rest is
        // given back.
        let raw = libc::mmap(
            std::ptr::null_mut(),
            len + HUGE_PAGE,
            libc::PROT_READ | libc::PROT_WRITE,
            libc::MAP_PRIVATE | libc::MAP_ANONYMOUS,
            -1,
            0,
        );
        if raw == libc::MAP_FAILED {
            return std::ptr::null_mut();
        }
        let start = raw as usize;
        let aligned = start.div_ceil(HUGE_PAGE) * HUGE_PAGE;
        if aligned > start {
            libc::munmap(raw, aligned - start);
        }
        let tail = start + len + HUGE_PAGE - (aligned + len);
        if tail > 0 {
            libc::munmap((aligned + len) as *mut libc::c_void, tail);
        }
        libc::madvise(aligned as *mut libc::c_void, len, libc::MADV_HUGEPAGE);
        aligned as *mut u8
    }

    pub unsafe fn unmap(ptr: *mut u8, size: usize) {
        libc::munmap(ptr as *mut libc::c_void, round_up(size));
    }

    /// The mapping at ptr grown or shrunk in place or moved by the kernel (no copy of its
    /// pages); null when it cannot be.
    pub unsafe fn remap(ptr: *mut u8, old: usize, new: usize) -> *mut u8 {
        let (old, new) = (round_up(old), round_up(new));
        let moved = libc::mremap(ptr as *mut libc::c_void, old, new, libc::MREMAP_MAYMOVE);
        if moved == libc::MAP_FAILED {
            return std::ptr::null_mut();
        }
        libc::madvise(moved, new, libc::MADV_HUGEPAGE);
        moved as *mut u8
    }
}

#[cfg(not(target_os = "linux"))]
mod os {
    pub unsafe fn map(_: usize) -> *mut u8 {
        unreachable!("only Linux maps")
    }
    pub unsafe fn unmap(_: *mut u8, _: usize) {
        unreachable!("only Linux maps")
    }
    pub unsafe fn remap(_: *mut u8, _: usize, _: usize) -> *mut u8 {
        unreachable!("only Linux maps")
    }
}

// SAFETY: every pointer handed out is either the system allocator's (and returned to it)
// or a fresh private mapping at least `layout.size()` long on a huge-page boundary (so
// aligned for every layout `mapped` accepts), unmapped once with the size it was made with.
unsafe impl GlobalAlloc for HugePageAlloc {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        if mapped(layout.size(), layout.align()) {
            os::map(layout.size())
        } else {
            System.alloc(layout)
        }
    }

    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        if mapped(layout.size(), layout.align()) {
            // Fresh anonymous pages are zero.
            os::map(layout.size())
        } else {
            System.alloc_zeroed(layout)
        }
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        if mapped(layout.size(), layout.align()) {
            os::unmap(ptr, layout.size())
        } else {
            System.dealloc(ptr, layout)
        }
    }

    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        let align = layout.align();
        match (mapped(layout.size(), align), mapped(new_size, align)) {
            (false, false) => System.realloc(ptr, layout, new_size),
            (true, true) => os::remap(ptr, layout.size(), new_size),
            _ => {
                let new_layout = Layout::from_size_align_unchecked(new_size, align);
                let moved = self.alloc(new_layout);
                if !moved.is_null() {
                    std::ptr::copy_nonoverlapping(ptr, moved, layout.size().min(new_size));
                    self.dealloc(ptr, layout);
                }
                moved
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every path of the allocator, called directly: small and large, grown across the
    /// threshold and within mapped sizes, zeroed, with the contents kept.
    #[test]
    fn buffers_keep_their_contents_across_every_kind_of_reallocation() {
        let a = HugePageAlloc;
        let sizes = [
            1000,
            THRESHOLD - 8,
            THRESHOLD,
            3 * THRESHOLD + 5,
            7 * HUGE_PAGE,
            100,
        ];
        unsafe {
            let layout = Layout::from_size_align(sizes[0], 8).unwrap();
            let mut p = a.alloc_zeroed(layout);
            assert!(!p.is_null());
            assert!(std::slice::from_raw_parts(p, sizes[0])
                .iter()
                .all(|&b| b == 0));
            let mut size = sizes[0];
            for i in 0..size {
                *p.add(i) = (i % 251) as u8;
            }
            for &new in &sizes[1..] {
                p = a.realloc(p, Layout::from_size_align(size, 8).unwrap(), new);
                assert!(!p.is_null());
                if mapped(new, 8) {
                    assert_eq!(p as usize % 4096, 0, "a mapping starts on a page");
                }
                let kept = size.min(new);
                let body = std::slice::from_raw_parts(p, kept);
                assert!(body.iter().enumerate().all(|(i, &b)| b == (i % 251) as u8));
                for i in kept..new {
                    *p.add(i) = (i % 251) as u8;
                }
                size = new;
            }
            a.dealloc(p, Layout::from_size_align(size, 8).unwrap());
            let big = Layout::from_size_align(3 * THRESHOLD, 64).unwrap();
            let z = a.alloc_zeroed(big);
            assert_eq!(z as usize % HUGE_PAGE, 0);
            assert!(std::slice::from_raw_parts(z, big.size())
                .iter()
                .all(|&b| b == 0));
            a.dealloc(z, big);
        }
    }
}
