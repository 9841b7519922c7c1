//! A fixed group of f64 lanes for collisions written once and run either on
//! one node (f64) or on LANES nodes at a time (`V`): the same IEEE
//! operations in the same order on every lane, so a node's result is the
//! same to the last bit either way, and the lane form compiles to vector
//! instructions (whole-array element-wise loops the compiler vectorises)
//! without depending on the loop vectoriser's judgement of a long loop body.
use std::ops::{Add, Div, Mul, Neg, Sub};

/// Lanes of `V`: 8 f64, one AVX-512 register or two AVX2 ones.
pub const LANES: usize = 8;

/// The arithmetic a lane-generic collision needs: f64 itself and `V`, each
/// with its operations against f64 scalars (applied to every lane).
pub trait Lane:
    Copy
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
    + Add<f64, Output = Self>
    + Sub<f64, Output = Self>
    + Mul<f64, Output = Self>
    + Div<f64, Output = Self>
{
    /// every lane v
    fn splat(v: f64) -> Self;
}

impl Lane for f64 {
    #[inline(always)]
    fn splat(v: f64) -> f64 {
        v
    }
}

macro_rules! ops {
    ($t:ident, $n:expr, $tr:ident, $f:ident, $op:tt) => {
        impl $tr for $t {
            type Output = $t;
            #[inline(always)]
            fn $f(self, o: $t) -> $t {
                let mut r = [0.0; $n];
                for k in 0..$n {
                    r[k] = self.0[k] $op o.0[k];
                }
                $t(r)
            }
        }
        impl $tr<f64> for $t {
            type Output = $t;
            #[inline(always)]
            fn $f(self, o: f64) -> $t {
                let mut r = [0.0; $n];
                for k in 0..$n {
                    r[k] = self.0[k] $op o;
                }
                $t(r)
            }
        }
        impl $tr<$t> for f64 {
            type Output = $t;
            #[inline(always)]
            fn $f(self, o: $t) -> $t {
                let mut r = [0.0; $n];
                for k in 0..$n {
                    r[k] = self $op o.0[k];
                }
                $t(r)
            }
        }
    };
}

/// A lane type of $n f64 values aligned to $align bytes, with `Lane`.
macro_rules! lane_type {
    ($(#[$doc:meta])* $t:ident, $n:expr, $align:literal) => {
        $(#[$doc])*
        #[derive(Debug, Clone, Copy, PartialEq)]
        #[repr(C, align($align))]
        pub struct $t(pub [f64; $n]);

        impl Lane for $t {
            #[inline(always)]
            fn splat(v: f64) -> $t {
                $t([v; $n])
            }
        }

        ops!($t, $n, Add, add, +);
        ops!($t, $n, Sub, sub, -);
        ops!($t, $n, Mul, mul, *);
        ops!($t, $n, Div, div, /);

        impl Neg for $t {
            type Output = $t;
            #[inline(always)]
            fn neg(self) -> $t {
                let mut r = [0.0; $n];
                for k in 0..$n {
                    r[k] = -self.0[k];
                }
                $t(r)
            }
        }
    };
}

lane_type!(
    /// LANES f64 values, operated on element-wise.
    V, LANES, 64
);

lane_type!(
    /// 4 f64 values, one AVX2 register: the lane group of the AVX2 build of
    /// the fused list sweep, whose 16 registers hold a collision's 19
    /// populations as 19 of these far better than as 19 register pairs of `V`.
    V4, 4, 32
);

#[cfg(test)]
mod tests {
    use super::*;

    /// Each lane computes what f64 computes, bit for bit.
    #[test]
    fn lanes_equal_scalar() {
        let a = V(std::array::from_fn(|k| 0.1 + k as f64 * 0.37));
        let b = V(std::array::from_fn(|k| 1.3 - k as f64 * 0.11));
        let r = (a * b - 2.0 * a / b + (-a) * 0.7) / 3.0 + 1.0;
        for k in 0..LANES {
            let (x, y) = (a.0[k], b.0[k]);
            assert_eq!(r.0[k], (x * y - 2.0 * x / y + (-x) * 0.7) / 3.0 + 1.0);
        }
        assert_eq!(V::splat(2.5).0, [2.5; LANES]);
        let (c, d) = (V4(std::array::from_fn(|k| a.0[k])), V4(std::array::from_fn(|k| b.0[k])));
        let r4 = (c * d - 2.0 * c / d + (-c) * 0.7) / 3.0 + 1.0;
        assert_eq!(r4.0, std::array::from_fn(|k| r.0[k]));
    }
}
