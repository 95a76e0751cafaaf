//! Branch-free forms of the small tests the collapse loop makes on a face's corners.
//!
//! Whether a face holds a vertex, where in the face it is, whether a neighbour was seen
//! before: the answers follow the order in which the corners happen to be stored, which no
//! branch predictor learns; as branches they were most of the decimation's mispredicted
//! branches. These compute the answer with arithmetic instead.

/// `if c { a } else { b }` as arithmetic, which the compiler cannot turn back into a branch.
#[inline]
pub fn select(c: bool, a: u32, b: u32) -> u32 {
    b ^ ((a ^ b) & (c as u32).wrapping_neg())
}

/// Whether face `f` has `v` as a corner.
#[inline]
pub fn holds(f: [u32; 3], v: u32) -> bool {
    (f[0] == v) | (f[1] == v) | (f[2] == v)
}

/// The place of corner `v` in face `f`: 0, 1 or 2 when `f` holds `v` once (0 also when it
/// does not hold it; 3 when it holds it at places 1 and 2).
#[inline]
pub fn corner_of(f: [u32; 3], v: u32) -> usize {
    (f[1] == v) as usize + 2 * (f[2] == v) as usize
}

/// A filter into a scratch list without a branch on the items: each pushed item is written
/// to the next free place, and the place moves on only past a kept one. Pushed from plain
/// loops (iterator adapters such as `flat_map` brought back the branches, and 2 % more
/// instructions).
pub struct Compact<'a, T> {
    buf: &'a mut Vec<T>,
    n: usize,
}

impl<'a, T: Copy + Default> Compact<'a, T> {
    /// Filters into `buf`, scratch that only grows (so it never needs filling first), at most
    /// `most` items.
    #[inline]
    pub fn new(buf: &'a mut Vec<T>, most: usize) -> Self {
        if buf.len() < most {
            buf.resize(most, T::default());
        }
        Self { buf, n: 0 }
    }

    /// Offers `item`; it stays if `keep`.
    #[inline]
    pub fn push(&mut self, item: T, keep: bool) {
        self.buf[self.n] = item;
        self.n += keep as usize;
    }

    /// How many were kept: they are the scratch's first ones, in order.
    #[inline]
    pub fn len(&self) -> usize {
        self.n
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn corner_tests_and_compaction() {
        assert_eq!((select(true, 3, 9), select(false, 3, 9)), (3, 9));
        assert!(holds([4, 7, 9], 9) && !holds([4, 7, 9], 5));
        assert_eq!([corner_of([4, 7, 9], 4), corner_of([4, 7, 9], 7), corner_of([4, 7, 9], 9)], [0, 1, 2]);
        let mut buf = vec![0u32; 1];
        let mut odd = Compact::new(&mut buf, 5);
        for x in 1..=5 {
            odd.push(x, x % 2 == 1);
        }
        let n = odd.len();
        assert_eq!(&buf[..n], &[1, 3, 5]);
        // The scratch keeps its length; a shorter run reuses it.
        let mut last = Compact::new(&mut buf, 2);
        last.push(8, false);
        last.push(6, true);
        let n = last.len();
        assert_eq!((&buf[..n], buf.len()), (&[6][..], 5));
    }
}
