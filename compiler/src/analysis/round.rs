//! The two roundings every change of fixed-point format is made of: floor and half-up from
//! one count of fraction bits to another. A leaf: the exact semantics of every operation
//! ([`super::fixed`]) and of a texture lookup ([`super::sample`]) are built on them.

/// `raw` at `from` fraction bits, re-expressed at `to`: exact when `to ≥ from`, else floor.
pub fn floor_to(raw: i128, from: u8, to: u8) -> i128 {
    if to >= from {
        raw << (to - from)
    } else {
        raw >> (from - to)
    }
}

/// `raw` at `from` fraction bits, rounded half-up to `to` (exact when `to ≥ from`).
pub fn half_up_to(raw: i128, from: u8, to: u8) -> i128 {
    if to >= from {
        raw << (to - from)
    } else {
        let k = from - to;
        (raw + (1i128 << (k - 1))) >> k
    }
}
