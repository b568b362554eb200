//! Memory for vectors whose elements borrow one step's data (the passes'
//! job lists hold slices of the atom arrays), kept from one step to the
//! next, so that a step allocates nothing. Per-thread buffers of plain
//! data use [`super::scratch`] instead.

use std::alloc::Layout;
use std::ptr::NonNull;

/// One vector's allocation between the steps that use it.
pub struct Reused {
    ptr: NonNull<u8>,
    /// What `ptr` was allocated with; size 0 for nothing kept.
    layout: Layout,
}

// SAFETY: a `Reused` owns an allocation holding no values; moving it
// across threads touches no data.
unsafe impl Send for Reused {}
// SAFETY: as for `Send`: a shared `Reused` gives no access to its memory.
unsafe impl Sync for Reused {}

impl Reused {
    pub const fn new() -> Self {
        Reused {
            ptr: NonNull::dangling(),
            layout: Layout::new::<()>(),
        }
    }

    /// An empty vector on the kept memory, if it was kept for elements of
    /// `T`'s size and alignment (each call site keeps one element type, in
    /// its lifetimes aside); else a new empty vector.
    pub fn take<T>(&mut self) -> Vec<T> {
        let t = Layout::new::<T>();
        let fits = t.size() > 0
            && self.layout.size() > 0
            && self.layout.align() == t.align()
            && self.layout.size().is_multiple_of(t.size());
        if !fits {
            return Vec::new();
        }
        let cap = self.layout.size() / t.size();
        let ptr = std::mem::replace(&mut self.ptr, NonNull::dangling());
        self.layout = Layout::new::<()>();
        // SAFETY: `ptr` is a vector's allocation of `layout`, made by the
        // global allocator: `cap` elements of `T`'s size and alignment.
        unsafe { Vec::from_raw_parts(ptr.as_ptr() as *mut T, 0, cap) }
    }

    /// Keep `v`'s memory (its elements are dropped first).
    pub fn put<T>(&mut self, mut v: Vec<T>) {
        v.clear();
        let t = Layout::new::<T>();
        if t.size() == 0 || v.capacity() == 0 {
            return;
        }
        let Ok(layout) = Layout::from_size_align(t.size() * v.capacity(), t.align()) else {
            return;
        };
        self.free();
        let mut v = std::mem::ManuallyDrop::new(v);
        self.ptr = NonNull::new(v.as_mut_ptr() as *mut u8).expect("a vector's allocation");
        self.layout = layout;
    }

    fn free(&mut self) {
        if self.layout.size() > 0 {
            // SAFETY: allocated by the global allocator with `layout`.
            unsafe { std::alloc::dealloc(self.ptr.as_ptr(), self.layout) };
            self.layout = Layout::new::<()>();
        }
    }
}

impl Drop for Reused {
    fn drop(&mut self) {
        self.free();
    }
}

impl Default for Reused {
    fn default() -> Self {
        Reused::new()
    }
}

/// A copy keeps nothing: the memory is one vector's.
impl Clone for Reused {
    fn clone(&self) -> Self {
        Reused::new()
    }
}

impl std::fmt::Debug for Reused {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "Reused({} bytes)", self.layout.size())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_vector_gets_back_the_memory_of_the_last_one() {
        let mut r = Reused::new();
        assert_eq!(r.take::<u64>().capacity(), 0, "nothing kept yet");
        let mut v: Vec<&u64> = Vec::with_capacity(100);
        let x = 7u64;
        v.push(&x);
        let p = v.as_ptr() as usize;
        r.put(v);
        // Another element type of the same size and alignment (another
        // lifetime, here another referent type) gets it, empty.
        let w: Vec<&i64> = r.take();
        assert_eq!((w.len(), w.capacity(), w.as_ptr() as usize), (0, 100, p));
        r.put(w);
        // Another alignment does not.
        assert_eq!(r.take::<[u32; 2]>().capacity(), 0);
        // Dropped with memory kept: freed (checked by Miri or sanitizers).
        let kept: Vec<u8> = Vec::with_capacity(10);
        r.put(kept);
    }
}
