//! Lights. The lecture's point light, with optional distance falloff.
//!
//! | key | type | default | meaning |
//! |---|---|---|---|
//! | `type` | `point` | required | the light kind |
//! | `position` | [x, y, z] | required | where it is |
//! | `color` | [r, g, b] | [1, 1, 1] | intensity `I_L` per channel |
//! | `falloff` | `none` \| `linear` \| `quadratic` | `none` | divide by 1, d or d² |

use crate::math::{Color, Ray, Vec3};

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

/// Lights beyond the lecture's point light. Like point lights they are not visible
/// themselves (camera rays pass through them); each is a source of [`LightSample`]s.
///
/// | `type` | keys (defaults) |
/// |---|---|
/// | `spot` | `position`, `direction` or `look_at`, `angle` (30: half-angle of the cone, degrees), `inner_angle` (0.8·angle: full intensity within), `color`, `falloff` |
/// | `directional` | `direction` (the way the light travels), `color` |
/// | `area` | `shape` = `rectangle` (`position` centre, edge vectors `u`, `v`), `disk` (`position`, `normal`, `radius`) or `sphere` (`position`, `radius`); `samples` (16), `color`, `falloff`, `visible` (false: camera and mirror rays see the shape in `color`) |
///
/// An area light of colour `I` taking `n` samples is `n` point lights of `I/n` at
/// stratified points of its shape (the sphere: of its silhouette disk seen from the
/// shading point), so an unblocked area light lights like a point light at its centre
/// (up to the spread of directions) and a partly blocked one gives the visible fraction:
/// a penumbra.
#[derive(Clone, Debug, PartialEq)]
pub enum ExtendedLight {
    Spot(SpotLight),
    Directional(DirectionalLight),
    Area(AreaLight),
}

/// A point light whose intensity fades from `cos_inner` to zero at `cos_outer` off its axis
/// (smoothstep in the cosine).
#[derive(Clone, Debug, PartialEq)]
pub struct SpotLight {
    pub position: Vec3,
    /// Unit axis of the cone, away from the light.
    pub direction: Vec3,
    pub color: Color,
    pub cos_outer: f32,
    pub cos_inner: f32,
    pub falloff: Falloff,
}

/// A light at infinity: the same direction and intensity everywhere.
#[derive(Clone, Debug, PartialEq)]
pub struct DirectionalLight {
    /// Unit direction the light travels (from the light towards the scene).
    pub direction: Vec3,
    pub color: Color,
}

#[derive(Clone, Debug, PartialEq)]
pub enum AreaShape {
    /// `center + a·u + b·v`, `a, b ∈ [−½, ½]`.
    Rectangle {
        center: Vec3,
        u: Vec3,
        v: Vec3,
    },
    Disk {
        center: Vec3,
        normal: Vec3,
        radius: f32,
    },
    Sphere {
        center: Vec3,
        radius: f32,
    },
}

#[derive(Clone, Debug, PartialEq)]
pub struct AreaLight {
    pub shape: AreaShape,
    pub color: Color,
    /// Shadow rays per shading point, stratified over the shape.
    pub samples: u32,
    pub falloff: Falloff,
    /// Camera, reflected and refracted rays that meet the shape see `color` (shadow rays
    /// pass through it). Off by default: the lecture's lights are not seen.
    pub visible: bool,
}

impl AreaLight {
    /// Where `ray` meets the light's shape (either side), if at `0 < t < t_max`.
    pub fn intersect(&self, ray: &Ray, t_max: f32) -> Option<f32> {
        let on_plane = |c: Vec3, n: Vec3| -> Option<(f32, Vec3)> {
            let denom = ray.dir.dot(n);
            if denom == 0.0 {
                return None;
            }
            let t = (c - ray.origin).dot(n) / denom;
            (t > 0.0 && t < t_max).then(|| (t, ray.at(t) - c))
        };
        match &self.shape {
            AreaShape::Rectangle { center, u, v } => {
                // d = a·u + b·v in the plane: a = (d × v)·n / n², b = (u × d)·n / n².
                let n = u.cross(*v);
                let (t, d) = on_plane(*center, n)?;
                let n2 = n.length_squared();
                let a = d.cross(*v).dot(n) / n2;
                let b = u.cross(d).dot(n) / n2;
                (a.abs() <= 0.5 && b.abs() <= 0.5).then_some(t)
            }
            AreaShape::Disk {
                center,
                normal,
                radius,
            } => {
                let (t, d) = on_plane(*center, *normal)?;
                (d.length_squared() <= radius * radius).then_some(t)
            }
            AreaShape::Sphere { center, radius } => {
                let oc = ray.origin - *center;
                let a = ray.dir.length_squared();
                let half_b = oc.dot(ray.dir);
                let c = oc.length_squared() - radius * radius;
                let disc = half_b * half_b - a * c;
                if disc < 0.0 {
                    return None;
                }
                let root = disc.sqrt();
                [(-half_b - root) / a, (-half_b + root) / a]
                    .into_iter()
                    .find(|&t| t > 0.0 && t < t_max)
            }
        }
    }
}

impl Falloff {
    #[inline]
    fn scale(self, distance: f32) -> f32 {
        match self {
            Falloff::None => 1.0,
            Falloff::Linear => 1.0 / distance,
            Falloff::Quadratic => 1.0 / (distance * distance),
        }
    }
}

/// A unit vector's two perpendicular unit vectors (Duff et al. 2017).
#[inline]
pub fn orthonormal_basis(n: Vec3) -> (Vec3, Vec3) {
    let sign = 1.0f32.copysign(n.z);
    let a = -1.0 / (sign + n.z);
    let b = n.x * n.y * a;
    (
        Vec3::new(1.0 + sign * n.x * n.x * a, sign * b, -sign * n.x),
        Vec3::new(b, sign + n.y * n.y * a, -n.y),
    )
}

/// Towards `target` from `p`, with intensity `color` scaled by `falloff`.
#[inline]
fn towards(p: Vec3, target: Vec3, color: Color, falloff: Falloff) -> Option<LightSample> {
    let to = target - p;
    let distance = to.length();
    if distance <= 0.0 || !distance.is_finite() {
        return None;
    }
    Some(LightSample {
        dir: to / distance,
        distance,
        intensity: color * falloff.scale(distance),
    })
}

impl ExtendedLight {
    /// Shadow rays this light asks for per shading point.
    pub fn samples(&self) -> u32 {
        match self {
            ExtendedLight::Area(a) => a.samples.max(1),
            _ => 1,
        }
    }

    /// Sample `k` of [`ExtendedLight::samples`] as seen from `p`; `(a, b) ∈ [0,1)²` is the
    /// jitter within the sample's stratum. `None`: nothing arrives (outside a spot's cone,
    /// or `p` at the light).
    #[inline]
    pub fn sample(&self, p: Vec3, k: u32, (a, b): (f32, f32)) -> Option<LightSample> {
        match self {
            ExtendedLight::Spot(s) => {
                let mut ls = towards(p, s.position, s.color, s.falloff)?;
                let cos = -ls.dir.dot(s.direction);
                let w = smoothstep(s.cos_outer, s.cos_inner, cos);
                if w <= 0.0 {
                    return None;
                }
                ls.intensity *= w;
                Some(ls)
            }
            ExtendedLight::Directional(d) => Some(LightSample {
                dir: -d.direction,
                // The largest finite extent: unbounded for any scene, and still a number
                // in `whitted explain --json`.
                distance: f32::MAX,
                intensity: d.color,
            }),
            ExtendedLight::Area(l) => {
                let n = l.samples.max(1);
                let (nx, ny) = crate::sampling::sampler::strata(n);
                let (sx, sy) = (
                    ((k % nx) as f32 + a) / nx as f32,
                    ((k / nx) as f32 + b) / ny as f32,
                );
                let point = match &l.shape {
                    AreaShape::Rectangle { center, u, v } => {
                        *center + *u * (sx - 0.5) + *v * (sy - 0.5)
                    }
                    AreaShape::Disk {
                        center,
                        normal,
                        radius,
                    } => {
                        let (t, b) = orthonormal_basis(*normal);
                        let (x, y) = crate::sampling::concentric_disk((sx, sy));
                        *center + (t * x + b * y) * *radius
                    }
                    AreaShape::Sphere { center, radius } => {
                        // The silhouette seen from p: the circle where the tangent cone
                        // touches, at R²/d before the centre, radius R·√(1 − R²/d²).
                        let to = *center - p;
                        let d = to.length();
                        if d <= *radius {
                            *center
                        } else {
                            let w = to / d;
                            let (t, b) = orthonormal_basis(w);
                            let r = *radius * (1.0 - (*radius / d).powi(2)).max(0.0).sqrt();
                            let (x, y) = crate::sampling::concentric_disk((sx, sy));
                            *center - w * (*radius * *radius / d) + (t * x + b * y) * r
                        }
                    }
                };
                towards(p, point, l.color / n as f32, l.falloff)
            }
        }
    }
}

#[inline]
fn smoothstep(e0: f32, e1: f32, x: f32) -> f32 {
    if e1 <= e0 {
        return if x >= e0 { 1.0 } else { 0.0 };
    }
    let t = ((x - e0) / (e1 - e0)).clamp(0.0, 1.0);
    t * t * (3.0 - 2.0 * t)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spot_cone_falls_off_between_inner_and_outer() {
        let spot = ExtendedLight::Spot(SpotLight {
            position: Vec3::new(0.0, 10.0, 0.0),
            direction: Vec3::NEG_Y,
            color: Color::ONE,
            cos_outer: 30f32.to_radians().cos(),
            cos_inner: 20f32.to_radians().cos(),
            falloff: Falloff::None,
        });
        let at = |deg: f32| {
            let x = 10.0 * deg.to_radians().tan();
            spot.sample(Vec3::new(x, 0.0, 0.0), 0, (0.5, 0.5))
                .map_or(0.0, |s| s.intensity.x)
        };
        assert_eq!(at(0.0), 1.0);
        assert_eq!(at(19.0), 1.0);
        assert_eq!(at(31.0), 0.0);
        let mid = at(25.0);
        assert!(mid > 0.0 && mid < 1.0);
    }

    #[test]
    fn directional_light_is_the_same_everywhere() {
        let d = ExtendedLight::Directional(DirectionalLight {
            direction: Vec3::NEG_Y,
            color: Color::splat(0.5),
        });
        let s = d.sample(Vec3::new(5.0, -3.0, 2.0), 0, (0.1, 0.9)).unwrap();
        assert_eq!(
            (s.dir, s.distance, s.intensity),
            (Vec3::Y, f32::MAX, Color::splat(0.5))
        );
    }

    #[test]
    fn rays_meet_area_light_shapes_where_the_geometry_says() {
        let light = |shape| AreaLight {
            shape,
            color: Color::ONE,
            samples: 1,
            falloff: Falloff::None,
            visible: true,
        };
        // A slanted parallelogram: centre (0, 4, 0), u = (2, 0, 0), v = (1, 0, 1).
        let rect = light(AreaShape::Rectangle {
            center: Vec3::new(0.0, 4.0, 0.0),
            u: Vec3::new(2.0, 0.0, 0.0),
            v: Vec3::new(1.0, 0.0, 1.0),
        });
        let up = |x: f32, z: f32| Ray::new(Vec3::new(x, 0.0, z), Vec3::Y);
        assert_eq!(rect.intersect(&up(0.0, 0.0), f32::INFINITY), Some(4.0));
        // c + 0.5·u + 0.4·v = (1.4, 4, 0.4) is inside; (1.6, 4, 0.4) = a 0.6 is not.
        assert_eq!(rect.intersect(&up(1.4, 0.4), f32::INFINITY), Some(4.0));
        assert_eq!(rect.intersect(&up(1.6, 0.4), f32::INFINITY), None);
        assert_eq!(rect.intersect(&up(0.0, 0.0), 3.9), None, "beyond t_max");
        let down = Ray::new(Vec3::new(0.0, 9.0, 0.0), Vec3::NEG_Y);
        assert_eq!(
            rect.intersect(&down, f32::INFINITY),
            Some(5.0),
            "both sides"
        );
        let disk = light(AreaShape::Disk {
            center: Vec3::new(0.0, 2.0, 0.0),
            normal: Vec3::NEG_Y,
            radius: 1.0,
        });
        assert_eq!(disk.intersect(&up(0.6, 0.79), f32::INFINITY), Some(2.0));
        assert_eq!(disk.intersect(&up(0.6, 0.81), f32::INFINITY), None);
        let ball = light(AreaShape::Sphere {
            center: Vec3::new(0.0, 0.0, 5.0),
            radius: 1.0,
        });
        let fwd = Ray::new(Vec3::ZERO, Vec3::Z);
        assert_eq!(ball.intersect(&fwd, f32::INFINITY), Some(4.0));
        let inside = Ray::new(Vec3::new(0.0, 0.0, 5.0), Vec3::Z);
        assert_eq!(ball.intersect(&inside, f32::INFINITY), Some(1.0));
    }

    #[test]
    fn area_samples_cover_the_shape_and_share_the_intensity() {
        let rect = ExtendedLight::Area(AreaLight {
            shape: AreaShape::Rectangle {
                center: Vec3::new(0.0, 4.0, 0.0),
                u: Vec3::new(2.0, 0.0, 0.0),
                v: Vec3::new(0.0, 0.0, 1.0),
            },
            color: Color::splat(8.0),
            samples: 4,
            falloff: Falloff::None,
            visible: false,
        });
        let mut total = Color::ZERO;
        for k in 0..4 {
            let s = rect.sample(Vec3::ZERO, k, (0.5, 0.5)).unwrap();
            let hit = s.dir * s.distance;
            assert!((hit.y - 4.0).abs() < 1e-5 && hit.x.abs() == 0.5 && hit.z.abs() == 0.25);
            total += s.intensity;
        }
        assert_eq!(total, Color::splat(8.0));
        let sphere = ExtendedLight::Area(AreaLight {
            shape: AreaShape::Sphere {
                center: Vec3::new(0.0, 0.0, 5.0),
                radius: 3.0,
            },
            color: Color::ONE,
            samples: 16,
            falloff: Falloff::None,
            visible: false,
        });
        for k in 0..16 {
            let s = sphere.sample(Vec3::ZERO, k, (0.3, 0.7)).unwrap();
            // Within the sphere's cone as seen from the point (half-angle asin(3/5)).
            let q = s.dir * s.distance;
            assert!((q - Vec3::new(0.0, 0.0, 5.0)).length() <= 3.0 + 1e-4);
            assert!(s.dir.z >= 0.8 - 1e-5, "{}", s.dir);
        }
    }
}
