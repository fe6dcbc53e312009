//! A fixed-capacity list, so the engine needs no allocator: the capacities are
//! the intro's limits, named where each list is declared.

use core::ops::{Deref, DerefMut};

/// Up to `N` values of `T`, stored inline.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct List<T: Copy + Default, const N: usize> {
    items: [T; N],
    len: usize,
}

/// The list was already at its capacity.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Full;

impl<T: Copy + Default, const N: usize> List<T, N> {
    pub fn new() -> Self {
        List { items: [T::default(); N], len: 0 }
    }
    pub fn push(&mut self, v: T) -> Result<usize, Full> {
        if self.len == N {
            return Err(Full);
        }
        self.items[self.len] = v;
        self.len += 1;
        Ok(self.len - 1)
    }
}

impl<T: Copy + Default, const N: usize> Default for List<T, N> {
    fn default() -> Self {
        Self::new()
    }
}

impl<T: Copy + Default, const N: usize> Deref for List<T, N> {
    type Target = [T];
    fn deref(&self) -> &[T] {
        &self.items[..self.len]
    }
}

impl<T: Copy + Default, const N: usize> DerefMut for List<T, N> {
    fn deref_mut(&mut self) -> &mut [T] {
        &mut self.items[..self.len]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn push_until_full() {
        let mut l: List<u8, 2> = List::new();
        assert_eq!(l.push(1), Ok(0));
        assert_eq!(l.push(2), Ok(1));
        assert_eq!(l.push(3), Err(Full));
        assert_eq!(&l[..], &[1, 2]);
    }
}
