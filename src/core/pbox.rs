//! A periodic cubic (or rectangular) box with minimum-image displacements.

/// Periodic box with edge lengths `l`, origin at 0.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PeriodicBox {
    pub l: [f64; 3],
}

impl PeriodicBox {
    /// A cube of edge `l`.
    pub fn cube(l: f64) -> Self {
        PeriodicBox { l: [l; 3] }
    }

    /// Box volume.
    pub fn volume(&self) -> f64 {
        self.l[0] * self.l[1] * self.l[2]
    }

    /// Wraps a position into [0, l) per axis.
    pub fn wrap(&self, mut x: [f64; 3]) -> [f64; 3] {
        for k in 0..3 {
            x[k] -= self.l[k] * (x[k] / self.l[k]).floor();
            if x[k] >= self.l[k] {
                x[k] -= self.l[k];
            }
        }
        x
    }

    /// Minimum-image displacement b - a.
    pub fn delta(&self, a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
        let mut d = [0.0; 3];
        for k in 0..3 {
            let mut v = b[k] - a[k];
            v -= self.l[k] * (v / self.l[k]).round();
            d[k] = v;
        }
        d
    }

    /// Minimum-image distance.
    pub fn dist(&self, a: [f64; 3], b: [f64; 3]) -> f64 {
        let d = self.delta(a, b);
        (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn minimum_image_and_wrap() {
        let b = PeriodicBox::cube(10.0);
        assert_eq!(b.delta([1.0, 0.0, 0.0], [9.0, 0.0, 0.0]), [-2.0, 0.0, 0.0]);
        assert!((b.dist([0.5, 0.5, 0.5], [9.5, 9.5, 9.5]) - 3f64.sqrt()).abs() < 1e-12);
        assert_eq!(b.wrap([-1.0, 10.0, 25.0]), [9.0, 0.0, 5.0]);
        // antisymmetry
        let d1 = b.delta([1.0, 2.0, 3.0], [8.0, 7.0, 1.0]);
        let d2 = b.delta([8.0, 7.0, 1.0], [1.0, 2.0, 3.0]);
        for k in 0..3 {
            assert_eq!(d1[k], -d2[k]);
        }
    }
}
