//! The wide BVH's big arrays (nodes, triangle blocks) on 2 MiB pages where Linux offers
//! them: [`Pages`].
//!
//! A walk jumps between nodes and blocks spread over the whole tree, so with 4 KiB pages
//! nearly every step of a ray on a large mesh also misses the TLB: the 940k-triangle
//! bunny's 43 MB tree spans 10,500 pages, while the CPU's TLBs hold one or two thousand.
//! In a virtual machine each of those misses walks two page tables. On 2 MiB pages the
//! same tree takes 22 entries.
//!
//! Linux backs memory with such pages when asked (`madvise(MADV_HUGEPAGE)`; transparent
//! huge pages in `madvise` mode, the common default) or always (`always` mode). The heap
//! gives no way to ask for one allocation, so an array of at least [`HUGE`] bytes is put
//! on an anonymous mapping of its own, its start aligned to 2 MiB and its whole 2 MiB
//! pages advised; the tail past the last whole page keeps small pages, so the array
//! takes no more memory than on the heap. Where the mapping or the advice fails, or on
//! other systems, the array stays an ordinary `Vec`, and nothing else changes: the
//! pages decide speed only.
//!
//! The mapping is reached through `memmap2` (a safe anonymous map and `advise`) and
//! `zerocopy` (a checked cast of its bytes to `[T]`), so there is no `unsafe` here.

use std::fmt;
use std::ops::{Deref, DerefMut};

use zerocopy::{FromBytes, Immutable, IntoBytes, KnownLayout};

/// A huge page, and the least size an array needs to be put on such pages.
pub(super) const HUGE: usize = 2 << 20;

/// A fixed-length array of `T`, on 2 MiB pages when it is large and the system offers
/// them (see the module docs); it reads and writes as a slice.
pub(super) struct Pages<T> {
    store: Store<T>,
    /// The address of the first item, for [`Pages::address`]: reading the slice checks
    /// the mapping's cast every time, too dear for the walks' prefetches.
    base: usize,
}

enum Store<T> {
    Heap(Vec<T>),
    #[cfg(target_os = "linux")]
    Mapped {
        map: memmap2::MmapMut,
        /// Where the array starts in the mapping: the first 2 MiB boundary.
        start: usize,
        len: usize,
    },
}

impl<T: FromBytes + IntoBytes + KnownLayout + Immutable + Copy> Pages<T> {
    /// `len` zeros (an anonymous mapping comes zeroed, so a large array costs no pass).
    pub fn zeroed(len: usize) -> Self {
        let store = Self::mapped(len).unwrap_or_else(|| Store::Heap(vec![T::new_zeroed(); len]));
        Self::new(store)
    }

    /// The items of `v` (copied onto huge pages when it is large).
    pub fn from_vec(v: Vec<T>) -> Self {
        match Self::mapped(v.len()) {
            Some(store) => {
                let mut p = Self::new(store);
                p.copy_from_slice(&v);
                p
            }
            None => Self::new(Store::Heap(v)),
        }
    }

    fn new(store: Store<T>) -> Self {
        let mut p = Self { store, base: 0 };
        p.base = p.as_ptr() as usize;
        p
    }

    /// The address of item `i`, for a prefetch: computed without reading the slice or a
    /// bounds check (nothing is read through it; any `i` is harmless).
    #[inline(always)]
    pub fn address(&self, i: usize) -> *const i8 {
        (self.base as *const i8).wrapping_add(i.wrapping_mul(size_of::<T>()))
    }

    /// A zeroed mapping for `len` items with its whole 2 MiB pages advised, if the array
    /// is large enough and the system grants the mapping.
    #[cfg(target_os = "linux")]
    fn mapped(len: usize) -> Option<Store<T>> {
        let bytes = len.checked_mul(size_of::<T>())?;
        if bytes < HUGE {
            return None;
        }
        let map = memmap2::MmapOptions::new()
            .len(bytes.checked_add(HUGE)?)
            .map_anon()
            .ok()?;
        let start = (map.as_ptr() as usize).next_multiple_of(HUGE) - map.as_ptr() as usize;
        // Refused when the kernel has no transparent huge pages: the array then simply
        // stays on small pages.
        let _ = map.advise_range(memmap2::Advice::HugePage, start, bytes / HUGE * HUGE);
        // The cast that every read makes, checked once here (2 MiB is aligned for any
        // `T` this holds).
        <[T]>::ref_from_bytes(&map[byte_range::<T>(start, len)]).ok()?;
        Some(Store::Mapped { map, start, len })
    }

    #[cfg(not(target_os = "linux"))]
    fn mapped(_len: usize) -> Option<Store<T>> {
        None
    }
}

impl<T> Pages<T> {
    /// Whether the array lies on a mapping of its own, advised to use huge pages (whether
    /// the kernel grants them is up to it).
    pub fn is_mapped(&self) -> bool {
        !matches!(self.store, Store::Heap(_))
    }
}

/// Where `len` items from `start` lie in their mapping's bytes.
#[cfg(target_os = "linux")]
#[inline(always)]
fn byte_range<T>(start: usize, len: usize) -> std::ops::Range<usize> {
    start..start + len * size_of::<T>()
}

impl<T: FromBytes + IntoBytes + KnownLayout + Immutable> Deref for Pages<T> {
    type Target = [T];

    #[inline(always)]
    fn deref(&self) -> &[T] {
        match &self.store {
            Store::Heap(v) => v,
            #[cfg(target_os = "linux")]
            Store::Mapped { map, start, len } => {
                let bytes = &map[byte_range::<T>(*start, *len)];
                <[T]>::ref_from_bytes(bytes).expect("the cast was checked when mapped")
            }
        }
    }
}

impl<T: FromBytes + IntoBytes + KnownLayout + Immutable> DerefMut for Pages<T> {
    fn deref_mut(&mut self) -> &mut [T] {
        match &mut self.store {
            Store::Heap(v) => v,
            #[cfg(target_os = "linux")]
            Store::Mapped { map, start, len } => {
                let bytes = &mut map[byte_range::<T>(*start, *len)];
                <[T]>::mut_from_bytes(bytes).expect("the cast was checked when mapped")
            }
        }
    }
}

impl<T: FromBytes + IntoBytes + KnownLayout + Immutable + Copy> Clone for Pages<T> {
    fn clone(&self) -> Self {
        Self::from_vec(self.to_vec())
    }
}

impl<T: FromBytes + IntoBytes + KnownLayout + Immutable> fmt::Debug for Pages<T> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("Pages")
            .field("len", &self.len())
            .field("mapped", &self.is_mapped())
            .finish()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_small_array_stays_on_the_heap() {
        let p = Pages::from_vec(vec![1u32, 2, 3]);
        assert!(!p.is_mapped());
        assert_eq!(&p[..], &[1, 2, 3]);
        let z = Pages::<u32>::zeroed(10);
        assert!(!z.is_mapped());
        assert_eq!(&z[..], &[0; 10]);
    }

    #[test]
    fn a_large_array_keeps_its_items_and_is_written_in_place() {
        let n = HUGE / 4 * 3 + 5;
        let v: Vec<u32> = (0..n as u32)
            .map(|i| i.wrapping_mul(2_654_435_761))
            .collect();
        let p = Pages::from_vec(v.clone());
        #[cfg(target_os = "linux")]
        assert!(p.is_mapped());
        assert_eq!(&p[..], &v[..]);
        let q = p.clone();
        assert_eq!(&q[..], &v[..]);
        // The prefetch address is the item's, in the copy as in the original.
        for i in [0, 1, n / 2, n - 1] {
            assert_eq!(p.address(i), (&p[i] as *const u32).cast::<i8>());
            assert_eq!(q.address(i), (&q[i] as *const u32).cast::<i8>());
        }
        let h = Pages::from_vec(vec![5u32; 9]);
        assert_eq!(h.address(8), (&h[8] as *const u32).cast::<i8>());

        let mut z = Pages::<u32>::zeroed(n);
        assert!(z.iter().all(|&w| w == 0));
        z[n - 1] = 7;
        z[0] = 3;
        assert_eq!((z[0], z[n - 1], z.len()), (3, 7, n));
    }

    #[test]
    fn a_mapped_array_starts_on_a_huge_page_boundary() {
        let z = Pages::<u32>::zeroed(HUGE);
        #[cfg(target_os = "linux")]
        assert_eq!(z.as_ptr() as usize % HUGE, 0);
        assert_eq!(z.len(), HUGE);
    }
}
