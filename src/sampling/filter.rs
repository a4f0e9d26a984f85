//! Reconstruction filters: how much a sample counts towards each pixel near it.
//!
//! | `filter` | default `filter_radius` | weight at offset `x` (pixels, per axis; the 2D weight is `w(dx)·w(dy)`) |
//! |---|---|---|
//! | `box` | 0.5 | 1 inside the radius |
//! | `tent` | 1.0 | `1 − |x|/r` |
//! | `gaussian` | 1.5 | `exp(−x²/2σ²) − exp(−r²/2σ²)`, σ = r/2 |
//! | `mitchell` | 2.0 | Mitchell–Netravali with B = C = 1/3, scaled to the radius (negative lobes) |
//!
//! A pixel's value is `Σ w·L / Σ w` over every sample within the radius of its centre,
//! whichever pixel (or tile) the sample was taken in. The box of radius 0.5, the default,
//! is the plain average of the pixel's own samples.

/// The closed set of filter shapes.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum FilterKind {
    #[default]
    Box,
    Tent,
    Gaussian,
    Mitchell,
}

impl FilterKind {
    pub const NAMES: [&'static str; 4] = ["box", "tent", "gaussian", "mitchell"];

    pub fn from_name(s: &str) -> Option<Self> {
        Some(match s {
            "box" => FilterKind::Box,
            "tent" => FilterKind::Tent,
            "gaussian" => FilterKind::Gaussian,
            "mitchell" => FilterKind::Mitchell,
            _ => return None,
        })
    }

    pub fn name(self) -> &'static str {
        Self::NAMES[self as usize]
    }

    /// The radius used when the scene gives none.
    pub fn default_radius(self) -> f32 {
        match self {
            FilterKind::Box => 0.5,
            FilterKind::Tent => 1.0,
            FilterKind::Gaussian => 1.5,
            FilterKind::Mitchell => 2.0,
        }
    }
}

/// A filter and its radius in pixels.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Filter {
    pub kind: FilterKind,
    pub radius: f32,
}

impl Default for Filter {
    fn default() -> Self {
        Filter {
            kind: FilterKind::Box,
            radius: 0.5,
        }
    }
}

impl Filter {
    pub fn new(kind: FilterKind, radius: f32) -> Self {
        Filter { kind, radius }
    }

    /// True for the plain per-pixel average (box of radius 0.5): no splatting needed.
    pub fn is_pixel_box(&self) -> bool {
        self.kind == FilterKind::Box && self.radius == 0.5
    }

    /// How many pixels beyond its own a sample can reach, on each side.
    pub fn reach(&self) -> u32 {
        (self.radius + 0.5).ceil() as u32
    }

    /// The 1D weight at offset `x` (pixels) from a pixel centre.
    #[inline]
    pub fn weight_1d(&self, x: f32) -> f32 {
        let r = self.radius;
        let x = x.abs();
        if x >= r {
            return 0.0;
        }
        match self.kind {
            FilterKind::Box => 1.0,
            FilterKind::Tent => 1.0 - x / r,
            FilterKind::Gaussian => {
                let s2 = 2.0 * (0.5 * r) * (0.5 * r);
                ((-x * x / s2).exp() - (-r * r / s2).exp()).max(0.0)
            }
            FilterKind::Mitchell => mitchell(2.0 * x / r),
        }
    }

    /// The 2D weight at offset `(dx, dy)`.
    #[inline]
    pub fn weight(&self, dx: f32, dy: f32) -> f32 {
        self.weight_1d(dx) * self.weight_1d(dy)
    }
}

/// Mitchell–Netravali on [0, 2] with B = C = 1/3.
fn mitchell(x: f32) -> f32 {
    const B: f32 = 1.0 / 3.0;
    const C: f32 = 1.0 / 3.0;
    let x = x.abs();
    let v = if x < 1.0 {
        (12.0 - 9.0 * B - 6.0 * C) * x * x * x
            + (-18.0 + 12.0 * B + 6.0 * C) * x * x
            + (6.0 - 2.0 * B)
    } else if x < 2.0 {
        (-B - 6.0 * C) * x * x * x
            + (6.0 * B + 30.0 * C) * x * x
            + (-12.0 * B - 48.0 * C) * x
            + (8.0 * B + 24.0 * C)
    } else {
        0.0
    };
    v / 6.0
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hand_computed_weights() {
        let tent = Filter::new(FilterKind::Tent, 2.0);
        assert_eq!(tent.weight_1d(0.0), 1.0);
        assert_eq!(tent.weight_1d(1.0), 0.5);
        assert_eq!(tent.weight_1d(-2.0), 0.0);
        let m = Filter::new(FilterKind::Mitchell, 2.0);
        // k(0) = (6 − 2B)/6 = 8/9; k(1) = B/6 = 1/18; k(2) = 0.
        assert!((m.weight_1d(0.0) - 8.0 / 9.0).abs() < 1e-6);
        assert!((m.weight_1d(1.0) - 1.0 / 18.0).abs() < 1e-6);
        assert_eq!(m.weight_1d(2.0), 0.0);
        // Negative lobe between 1 and 2 (at 1.5: (−7/3·3.375 + 12·2.25 − 20·1.5 + 32/3)/6).
        let v = (-7.0 / 3.0 * 3.375 + 12.0 * 2.25 - 20.0 * 1.5 + 32.0 / 3.0) / 6.0;
        assert!((m.weight_1d(1.5) - v).abs() < 1e-6 && v < 0.0);
        let g = Filter::new(FilterKind::Gaussian, 1.5);
        let s2 = 2.0 * 0.75f32 * 0.75;
        assert!((g.weight_1d(0.5) - ((-0.25 / s2).exp() - (-2.25 / s2).exp())).abs() < 1e-6);
        assert_eq!(g.weight_1d(1.5), 0.0);
        let b = Filter::default();
        assert!(b.is_pixel_box());
        assert_eq!((b.weight(0.49, -0.49), b.weight(0.5, 0.0)), (1.0, 0.0));
        assert_eq!(Filter::new(FilterKind::Mitchell, 2.0).reach(), 3);
    }
}
