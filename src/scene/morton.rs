//! 3-D Morton (Z-order) codes on the finest voxel grid.
//!
//! Leaves are stored sorted by the Morton code of their minimum corner, so the leaves inside any
//! octree node form one contiguous run and point lookup is a binary search.

/// Most grid bits per axis: the root is at most `2^MAX_DEPTH` finest cells wide.
///
/// 19 bits per axis leave room for the 5-bit level in a leaf key (3 × 19 + 5 = 62 bits).
pub const MAX_DEPTH: u32 = 19;

/// Spreads the low 21 bits of `v` so that bit `i` lands on bit `3 i`.
#[inline]
fn split3(v: u32) -> u64 {
    let mut x = u64::from(v) & 0x1f_ffff;
    x = (x | (x << 32)) & 0x001f_0000_0000_ffff;
    x = (x | (x << 16)) & 0x001f_0000_ff00_00ff;
    x = (x | (x << 8)) & 0x100f_00f0_0f00_f00f;
    x = (x | (x << 4)) & 0x10c3_0c30_c30c_30c3;
    x = (x | (x << 2)) & 0x1249_2492_4924_9249;
    x
}

/// Inverse of [`split3`].
#[inline]
fn compact3(v: u64) -> u32 {
    let mut x = v & 0x1249_2492_4924_9249;
    x = (x | (x >> 2)) & 0x10c3_0c30_c30c_30c3;
    x = (x | (x >> 4)) & 0x100f_00f0_0f00_f00f;
    x = (x | (x >> 8)) & 0x001f_0000_ff00_00ff;
    x = (x | (x >> 16)) & 0x001f_0000_0000_ffff;
    x = (x | (x >> 32)) & 0x1f_ffff;
    x as u32
}

/// Morton code of the finest cell `(x, y, z)` (each `< 2^21`).
///
/// ```
/// use dragonpath::scene::morton::{encode, decode};
/// assert_eq!(encode(1, 0, 0), 1);
/// assert_eq!(encode(0, 1, 0), 2);
/// assert_eq!(encode(0, 0, 1), 4);
/// assert_eq!(decode(encode(5, 9, 300)), [5, 9, 300]);
/// ```
#[inline]
pub fn encode(x: u32, y: u32, z: u32) -> u64 {
    split3(x) | (split3(y) << 1) | (split3(z) << 2)
}

/// Cell coordinates `[x, y, z]` of a Morton code.
#[inline]
pub fn decode(code: u64) -> [u32; 3] {
    [compact3(code), compact3(code >> 1), compact3(code >> 2)]
}

/// Number of finest cells (Morton codes) covered by a node of `level` (`8^level`).
#[inline]
pub fn span(level: u32) -> u64 {
    1u64 << (3 * level)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};

    #[test]
    fn encode_decode_round_trip_on_random_cells() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
        for _ in 0..10_000 {
            let c = [
                rng.random_range(0..1u32 << MAX_DEPTH),
                rng.random_range(0..1u32 << MAX_DEPTH),
                rng.random_range(0..1u32 << MAX_DEPTH),
            ];
            assert_eq!(decode(encode(c[0], c[1], c[2])), c);
        }
    }

    #[test]
    fn node_children_are_contiguous_runs() {
        // The 8 children of a level-2 node at the origin occupy consecutive spans of 8 codes.
        for child in 0..8u64 {
            let c = decode(child * span(1));
            assert!(c.iter().all(|v| v % 2 == 0 && *v < 4));
        }
    }
}
