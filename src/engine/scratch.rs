//! Per-thread scratch buffers reused across steps, so the force loops
//! allocate (and zero) their batch buffers once per thread, not once per
//! chunk and step.

use std::any::Any;
use std::cell::RefCell;
use std::ops::{Deref, DerefMut};

thread_local! {
    static FREE: RefCell<Vec<Box<dyn Any>>> = const { RefCell::new(Vec::new()) };
}

/// A buffer borrowed from this thread's free list; it goes back on drop.
pub struct Scratch<T: Any>(Option<Box<T>>);

/// A `T` from this thread's free list, or a new one from `make`. Its
/// contents are whatever the last user left: callers reset what they read.
pub fn take<T: Any>(make: fn() -> Box<T>) -> Scratch<T> {
    let found = FREE.with(|f| {
        let mut f = f.borrow_mut();
        let k = f.iter().position(|b| b.is::<T>())?;
        f.swap_remove(k).downcast::<T>().ok()
    });
    Scratch(Some(found.unwrap_or_else(make)))
}

/// Room in this thread's free list for `n` buffers, so that returning
/// them never grows it.
pub fn reserve(n: usize) {
    FREE.with(|f| {
        let mut f = f.borrow_mut();
        let more = n.saturating_sub(f.len());
        f.reserve(more);
    });
}

impl<T: Any> Deref for Scratch<T> {
    type Target = T;
    fn deref(&self) -> &T {
        self.0.as_ref().expect("scratch buffer present until drop")
    }
}

impl<T: Any> DerefMut for Scratch<T> {
    fn deref_mut(&mut self) -> &mut T {
        self.0.as_mut().expect("scratch buffer present until drop")
    }
}

impl<T: Any> Drop for Scratch<T> {
    fn drop(&mut self) {
        if let Some(b) = self.0.take() {
            FREE.with(|f| f.borrow_mut().push(b));
        }
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn buffers_come_back_and_are_reused() {
        let p = {
            let mut a = super::take(|| Box::new([0u64; 4]));
            a[0] = 7;
            &*a as *const [u64; 4] as usize
        };
        let b = super::take(|| Box::new([0u64; 4]));
        assert_eq!(&*b as *const [u64; 4] as usize, p, "same buffer again");
        assert_eq!(b[0], 7, "contents are left as they were");
        let c = super::take(|| Box::new([0u64; 4]));
        assert_ne!(
            &*c as *const [u64; 4] as usize, p,
            "a second one while the first is out"
        );
    }
}
