//! How the work of one contact is spread: over the [`TILE`] lanes of a GPU tile, or over
//! the same lanes in turn in one thread ([`Serial`], the CPU and the GPU's thread-per-
//! particle kernels). Both give the same bits: lane `l` folds items `l, l + TILE, ...` in
//! that order, and the lanes' results are combined by the same butterfly, so the order of
//! every floating-point sum is fixed by the item count alone, not by the hardware.

use crate::math::{Real, Vec3};

/// Lanes that share one contact. Eight: a dodecahedron pair has 24 face axes, 30 edges per
/// body and 24 faces to clip, three or four items a lane, and a warp then holds four pairs.
pub const TILE: usize = 8;

/// A value folded over items and lanes ([`Lanes::fold`]).
///
/// `join` must be commutative to the bit (sums of floats, minima with an index to break
/// ties), so that every lane of a tile ends with the same value and takes the same
/// branches after a fold.
pub trait Fold: Copy {
    /// The value of no items.
    const EMPTY: Self;
    /// Both values combined.
    fn join(self, other: Self) -> Self;
    /// `true` when no further item can change what the caller reads: the fold may stop.
    /// A done value must stay done under `join`; what else it holds is not read.
    #[inline(always)]
    fn done(&self) -> bool {
        false
    }
    /// The value with each of its 32-bit words replaced by `f(word)`, field by field: a
    /// GPU shuffle moves a value one word at a time.
    fn map_words(self, f: &mut impl FnMut(u32) -> u32) -> Self;
}

/// Where a contact's items run (see the module documentation).
pub trait Lanes {
    /// `item(0) ... item(count - 1)` folded: lane `l` joins items `l, l + TILE, ...` in
    /// order, then lane `l` joins lane `l + h` for h = TILE/2, ..., 1. Every lane gets the
    /// result.
    fn fold<T: Fold>(&self, count: usize, item: impl FnMut(usize) -> T) -> T;
    /// `true` in the one lane that writes a result.
    fn leader(&self) -> bool;
}

/// All [`TILE`] lanes in turn, in one thread, in the order the butterfly joins them.
pub struct Serial;

impl Lanes for Serial {
    #[inline(always)]
    fn fold<T: Fold>(&self, count: usize, mut item: impl FnMut(usize) -> T) -> T {
        const { assert!(TILE == 8, "the butterfly below is written out for 8 lanes") };
        let mut lane = |l: usize| {
            let mut acc = T::EMPTY;
            let mut k = l;
            while k < count {
                acc = acc.join(item(k));
                if acc.done() {
                    break;
                }
                k += TILE;
            }
            acc
        };
        // The butterfly's joins as lane 0 makes them (the partner on the right), each lane
        // folded when it is needed, so that at most three values are live; a done value
        // stays done under every later join.
        let mut pair = |x: usize, y: usize| {
            let a = lane(x);
            if a.done() {
                return a;
            }
            a.join(lane(y))
        };
        let l04 = pair(0, 4);
        if l04.done() {
            return l04;
        }
        let low = l04.join(pair(2, 6));
        if low.done() {
            return low;
        }
        let l15 = pair(1, 5);
        if l15.done() {
            return l15;
        }
        low.join(l15.join(pair(3, 7)))
    }

    #[inline(always)]
    fn leader(&self) -> bool {
        true
    }
}

/// [`Fold::map_words`] for one [`Real`].
#[inline(always)]
pub fn map_real(x: Real, f: &mut impl FnMut(u32) -> u32) -> Real {
    #[cfg(not(feature = "f64"))]
    {
        Real::from_bits(f(x.to_bits()))
    }
    #[cfg(feature = "f64")]
    {
        let b = x.to_bits();
        Real::from_bits(u64::from(f(b as u32)) | (u64::from(f((b >> 32) as u32)) << 32))
    }
}

/// [`Fold::map_words`] for a [`Vec3`].
#[inline(always)]
pub fn map_vec3(v: Vec3, f: &mut impl FnMut(u32) -> u32) -> Vec3 {
    Vec3::new(map_real(v.x, f), map_real(v.y, f), map_real(v.z, f))
}

/// [`Fold::map_words`] for a `u64`.
#[inline(always)]
pub fn map_u64(x: u64, f: &mut impl FnMut(u32) -> u32) -> u64 {
    u64::from(f(x as u32)) | (u64::from(f((x >> 32) as u32)) << 32)
}

/// The least of some values with the index that gave it (the lowest index on ties), or
/// a flag that some value was not positive (`apart`, which is done). A serial loop over
/// the indices in order that keeps the first strict minimum and stops at the first
/// non-positive value gives the same result.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Least {
    /// The least value (infinite for none).
    pub value: Real,
    /// Its index.
    pub index: u32,
    /// 1 when some value was not positive (or NaN).
    pub apart: u32,
}

impl Least {
    /// `value` at `index`: a candidate when positive, `apart` otherwise.
    #[inline(always)]
    pub fn of(value: Real, index: usize) -> Least {
        if value > 0.0 {
            Least { value, index: index as u32, apart: 0 }
        } else {
            Least { apart: 1, ..Least::EMPTY }
        }
    }
}

impl Fold for Least {
    const EMPTY: Least = Least { value: Real::INFINITY, index: u32::MAX, apart: 0 };

    #[inline(always)]
    fn join(self, o: Least) -> Least {
        let apart = self.apart | o.apart;
        let first = self.value < o.value || (self.value == o.value && self.index < o.index);
        let best = if first { self } else { o };
        Least { apart, ..best }
    }

    #[inline(always)]
    fn done(&self) -> bool {
        self.apart != 0
    }

    #[inline(always)]
    fn map_words(self, f: &mut impl FnMut(u32) -> u32) -> Least {
        Least { value: map_real(self.value, f), index: f(self.index), apart: f(self.apart) }
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    /// A sum, to see the order in which a fold adds.
    #[derive(Clone, Copy, Debug, PartialEq)]
    struct Sum(Real);

    impl Fold for Sum {
        const EMPTY: Sum = Sum(0.0);
        fn join(self, o: Sum) -> Sum {
            Sum(self.0 + o.0)
        }
        fn map_words(self, f: &mut impl FnMut(u32) -> u32) -> Sum {
            Sum(map_real(self.0, f))
        }
    }

    /// A GPU tile's lanes run one at a time, with the butterfly as a GPU runs it: every
    /// lane joins the words its partner's value moved in; all lanes must end equal.
    pub(crate) struct EmulatedTile;

    impl Lanes for EmulatedTile {
        fn fold<T: Fold>(&self, count: usize, mut item: impl FnMut(usize) -> T) -> T {
            let mut acc = [T::EMPTY; TILE];
            for (l, lane) in acc.iter_mut().enumerate() {
                let mut k = l;
                while k < count && !lane.done() {
                    *lane = lane.join(item(k));
                    k += TILE;
                }
            }
            let mut h = TILE / 2;
            while h > 0 {
                let prev = acc;
                for l in 0..TILE {
                    // Through the words, as a shuffle moves them.
                    acc[l] = prev[l].join(prev[l ^ h].map_words(&mut |w| w));
                }
                h /= 2;
            }
            let words = |v: &T| {
                let mut w = std::vec::Vec::new();
                v.map_words(&mut |x| {
                    w.push(x);
                    x
                });
                w
            };
            assert!(acc.iter().all(|v| v.done() == acc[0].done()), "lanes disagree on done");
            if !acc[0].done() {
                assert!(acc.iter().all(|v| words(v) == words(&acc[0])), "lanes end with different bits");
            }
            acc[0]
        }
        fn leader(&self) -> bool {
            true
        }
    }

    #[test]
    fn serial_adds_in_the_order_of_the_tiles_butterfly() {
        // Values whose sum depends on the order of the additions.
        let v = |k: usize| Sum(((k * 7919) % 101) as Real * 1e-3 + if k.is_multiple_of(5) { 1e4 } else { 0.0 });
        for count in [0, 1, 3, 8, 9, 24, 30, 61] {
            let s = Serial.fold(count, v);
            let e = EmulatedTile.fold(count, v);
            assert_eq!(s.0.to_bits(), e.0.to_bits(), "count {count}");
        }
    }

    #[test]
    fn least_matches_the_serial_scan_and_stops_at_a_non_positive_value() {
        let values: [Real; 12] = [3.0, 2.0, 5.0, 2.0, 9.0, 2.5, 2.0, 4.0, 7.0, 2.0, 8.0, 6.0];
        let got = Serial.fold(values.len(), |k| Least::of(values[k], k));
        assert_eq!(got, Least { value: 2.0, index: 1, apart: 0 });
        assert_eq!(EmulatedTile.fold(values.len(), |k| Least::of(values[k], k)), got);
        let mut calls = 0;
        let with_zero = |k: usize| {
            calls += 1;
            Least::of(if k == 2 { 0.0 } else { values[k] }, k)
        };
        assert!(Serial.fold(values.len(), with_zero).done());
        // Lanes in the butterfly's order: lane 0 takes items 0 and 8, lane 4 item 4, lane
        // 2 item 2: done.
        assert_eq!(calls, 4, "the fold went on after a done value");
        assert!(EmulatedTile.fold(values.len(), |k| Least::of(if k == 7 { Real::NAN } else { values[k] }, k)).done());
    }
}
