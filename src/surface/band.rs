//! The smooth surface's storage: only the band cells (every cell touching an object
//! surface face, on either side, including cells just outside the lattice box), each with
//! its int8 coefficient, found in O(1) through a hash of the packed lattice point.
//!
//! Memory per band cell: 8 bytes of key and 4 of slot in the table (at its load factor of
//! at most 7/8, about 14 bytes) plus 8 bytes of key and 1 of coefficient in the arrays:
//! about 23 bytes (`SurfaceBand::bytes` counts it).

use std::collections::HashMap;
use std::hash::{BuildHasherDefault, Hasher};

use super::coefficient::dequantize;

/// A lattice point packed in 63 bits: 21 bits per axis with an offset of 2^20.
pub type BandKey = u64;

const AXIS_BITS: u32 = 21;
const AXIS_OFFSET: i64 = 1 << 20;

/// Packs a lattice point with every coordinate in [−2^20, 2^20).
#[inline]
pub fn pack(p: [i64; 3]) -> BandKey {
    let m = (1u64 << AXIS_BITS) - 1;
    let f = |c: i64| ((c + AXIS_OFFSET) as u64) & m;
    f(p[0]) | (f(p[1]) << AXIS_BITS) | (f(p[2]) << (2 * AXIS_BITS))
}

#[inline]
pub fn unpack(k: BandKey) -> [i64; 3] {
    let m = (1u64 << AXIS_BITS) - 1;
    let f = |v: u64| (v & m) as i64 - AXIS_OFFSET;
    [f(k), f(k >> AXIS_BITS), f(k >> (2 * AXIS_BITS))]
}

/// Whether every coordinate can be packed.
pub fn packable(p: [i64; 3]) -> bool {
    p.iter().all(|&c| (-AXIS_OFFSET..AXIS_OFFSET).contains(&c))
}

/// Fibonacci hashing of the packed key: the keys are dense and structured, one multiply
/// spreads them, and SipHash would cost more than the look-up it serves.
#[derive(Default, Clone, Copy)]
pub struct KeyHasher(u64);

impl Hasher for KeyHasher {
    fn finish(&self) -> u64 {
        self.0
    }
    fn write(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.0 = (self.0 ^ b as u64).wrapping_mul(0x100000001b3);
        }
    }
    fn write_u64(&mut self, k: u64) {
        let h = k.wrapping_mul(0x9E37_79B9_7F4A_7C15);
        self.0 = h ^ (h >> 29);
    }
}

type KeyMap = HashMap<BandKey, u32, BuildHasherDefault<KeyHasher>>;

#[derive(Debug, Clone, Default)]
pub struct SurfaceBand {
    keys: Vec<BandKey>,
    coeffs: Vec<i8>,
    slots: KeyMap,
}

impl SurfaceBand {
    /// A band from (point, coefficient) pairs with distinct points.
    pub fn new(cells: Vec<(BandKey, i8)>) -> Self {
        let mut slots = KeyMap::with_capacity_and_hasher(cells.len(), Default::default());
        let mut keys = Vec::with_capacity(cells.len());
        let mut coeffs = Vec::with_capacity(cells.len());
        for (i, (k, c)) in cells.into_iter().enumerate() {
            slots.insert(k, i as u32);
            keys.push(k);
            coeffs.push(c);
        }
        SurfaceBand {
            keys,
            coeffs,
            slots,
        }
    }

    pub fn len(&self) -> usize {
        self.keys.len()
    }

    pub fn is_empty(&self) -> bool {
        self.keys.is_empty()
    }

    /// The slot of lattice point p, if it is a band cell.
    #[inline]
    pub fn slot(&self, p: [i64; 3]) -> Option<usize> {
        if !packable(p) {
            return None;
        }
        self.slots.get(&pack(p)).map(|&s| s as usize)
    }

    /// The raw coefficient of lattice point p, if it is a band cell.
    #[inline]
    pub fn coefficient(&self, p: [i64; 3]) -> Option<i8> {
        self.slot(p).map(|s| self.coeffs[s])
    }

    /// The distance in cube sides (positive inside) of band cell p.
    pub fn distance(&self, p: [i64; 3]) -> Option<f64> {
        self.coefficient(p).map(dequantize)
    }

    pub fn point(&self, slot: usize) -> [i64; 3] {
        unpack(self.keys[slot])
    }

    pub fn coefficients(&self) -> &[i8] {
        &self.coeffs
    }

    pub fn coefficients_mut(&mut self) -> &mut [i8] {
        &mut self.coeffs
    }

    /// Every band cell's lattice point, in slot order.
    pub fn points(&self) -> impl Iterator<Item = [i64; 3]> + '_ {
        self.keys.iter().map(|&k| unpack(k))
    }

    /// Bytes held: the arrays plus the hash table (keys, slots and one control byte per
    /// bucket).
    pub fn bytes(&self) -> usize {
        self.keys.capacity() * 8 + self.coeffs.capacity() + self.slots.capacity() * (8 + 4 + 1)
    }
}
