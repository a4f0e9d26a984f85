//! Lights. The lecture's point light, with optional distance falloff.
//!
//! | key | type | default | meaning |
//! |---|---|---|---|
//! | `type` | `point` | required | the light kind |
//! | `position` | [x, y, z] | required | where it is |
//! | `color` | [r, g, b] | [1, 1, 1] | intensity `I_L` per channel |
//! | `falloff` | `none` \| `linear` \| `quadratic` | `none` | divide by 1, d or d² |

use crate::math::{Color, Vec3};

#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Falloff {
    #[default]
    None,
    Linear,
    Quadratic,
}

impl Falloff {
    pub const NAMES: [&'static str; 3] = ["none", "linear", "quadratic"];
    pub fn from_name(s: &str) -> Option<Self> {
        Some(match s {
            "none" => Falloff::None,
            "linear" => Falloff::Linear,
            "quadratic" => Falloff::Quadratic,
            _ => return None,
        })
    }
}

#[derive(Clone, Debug, PartialEq)]
pub struct PointLight {
    pub position: Vec3,
    pub color: Color,
    pub falloff: Falloff,
}

#[derive(Clone, Debug, PartialEq)]
pub enum Light {
    Point(PointLight),
}

/// What a shading point sees of a light.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LightSample {
    /// Unit vector from the shading point towards the light.
    pub dir: Vec3,
    /// Distance to the light (the shadow ray's extent).
    pub distance: f32,
    /// `I_L` arriving at the point.
    pub intensity: Color,
}

impl Light {
    pub fn point(position: Vec3, color: Color) -> Self {
        Light::Point(PointLight {
            position,
            color,
            falloff: Falloff::None,
        })
    }

    /// The light as seen from `p`; `None` if `p` is at the light itself.
    #[inline]
    pub fn sample(&self, p: Vec3) -> Option<LightSample> {
        match self {
            Light::Point(l) => {
                let to = l.position - p;
                let distance = to.length();
                if distance <= 0.0 || !distance.is_finite() {
                    return None;
                }
                let scale = match l.falloff {
                    Falloff::None => 1.0,
                    Falloff::Linear => 1.0 / distance,
                    Falloff::Quadratic => 1.0 / (distance * distance),
                };
                Some(LightSample {
                    dir: to / distance,
                    distance,
                    intensity: l.color * scale,
                })
            }
        }
    }
}
