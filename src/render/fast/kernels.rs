//! Stage 2–6 (fast path) — the Whitted recursion as a wavefront over sixteen-lane chunks.
//!
//! A strip of tiles is rendered tile by tile. Each tile's primary rays are made sixteen at a
//! time and traced at once; every chunk is intersected, shaded, and its shadow rays traced,
//! in [`Lanes`]; reflected and refracted rays are appended to the next depth's batch (SoA,
//! reused across tiles and frames: no allocation per ray) with their weight `Π k` and
//! pixel, and traced as chunks of their own once the depth is done. Each pixel gathers
//! `Σ (Π k) · I_local` over its ray tree: the reference's `I = I_local + k·I_child`
//! expanded, so the two differ by float rounding only.
//!
//! Every kernel repeats the scalar code's arithmetic in the same order (the formulas are
//! those of `geometry/*.rs`, `shading/*.rs` and `render/integrator.rs`), so hit decisions
//! are bit-identical; the tests compare whole frames against `render`.

use super::compiled::{Columns, Compiled, Cone, FastShape, Placement};
use super::{CameraFrame, N, View};
use crate::accel::wide::Tracing;
use crate::geometry::{Primitive, Shape, ShapeHit};
use crate::math::{Color, Ray, Rng, Vec3};
use crate::render::integrator::{fresnel, ray_hash, transmittance};
use crate::render::splat::Splats;
use crate::render::{MediumStack, RayStats};
use crate::sampling::sampler::{self, CameraSample};
use crate::scene::Scene;
use crate::shading::{Falloff, FresnelMode, Light, Material, Pattern, PatternKind};
use crate::simd::{Lanes16 as Lanes, Mask, V3, offset_origin};

/// Tile width in pixels: 32 × [`super::STRIP_ROWS`] primary rays per wavefront.
pub const TILE_W: u32 = 32;

/// What a strip needs to know about the frame; shared by all strips.
pub struct StripJob<'a> {
    pub scene: &'a Scene,
    pub compiled: &'a Compiled,
    pub camera: &'a CameraFrame,
    /// The strip's columns: `x0..x0 + width` of the image (`out` holds `width` a row).
    pub x0: u32,
    pub width: u32,
    /// First row of the strip, and one past its last.
    pub y0: u32,
    pub y1: u32,
    /// Where the primary rays come from.
    pub primary: Primary,
    pub view: View,
    /// Per primitive, the cone of eye directions that can meet it (`Compiled::eye_cones`).
    pub eye_cones: &'a [Option<Cone>],
}

/// How a strip's primary rays are made.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Primary {
    /// One ray a pixel, through this offset in every pixel (the viewer's frames; (0.5,
    /// 0.5) is the centre, as `render` at 1 spp), from [`StripJob::camera`].
    Jitter(f32, f32),
    /// The scene's own samples: `scene.settings.samples` a pixel placed by its sampler
    /// and seed, through its camera and lens, averaged as `render_pixel` averages them.
    Scene,
    /// The camera rays in [`Workspace::rays`], each traced into its own slot of `out`
    /// (adaptive sampling's points of one round); the strip's rows and columns are unused.
    Rays,
}

/// The rays of one depth, structure of arrays. `pixel` indexes the strip's output.
#[derive(Default)]
struct RayBatch {
    ox: Vec<f32>,
    oy: Vec<f32>,
    oz: Vec<f32>,
    dx: Vec<f32>,
    dy: Vec<f32>,
    dz: Vec<f32>,
    weight: Vec<f32>,
    /// What Beer–Lambert absorption leaves of the ray's radiance along its ancestors, per
    /// channel (1 without absorbing materials).
    through: [Vec<f32>; 3],
    /// The ray's time in the shutter (0 in a still scene).
    time: Vec<f32>,
    pixel: Vec<u32>,
    media: Vec<u32>,
    /// Rays this batch may still take: what is left of the tile's [`TILE_RAYS_PER_PIXEL`].
    limit: usize,
}

impl RayBatch {
    fn len(&self) -> usize {
        self.pixel.len()
    }

    fn clear(&mut self) {
        self.ox.clear();
        self.oy.clear();
        self.oz.clear();
        self.dx.clear();
        self.dy.clear();
        self.dz.clear();
        self.weight.clear();
        self.through.iter_mut().for_each(Vec::clear);
        self.time.clear();
        self.pixel.clear();
        self.media.clear();
    }

    /// Appends the rays of the lanes in `bits`, in lane order.
    #[inline(always)]
    #[allow(clippy::too_many_arguments)] // one per field of the batch
    fn push_lanes<L: Lanes>(
        &mut self,
        bits: u32,
        o: &V3<L>,
        d: &V3<L>,
        weight: &[f32; N],
        through: &V3<L>,
        time: &[f32; N],
        pixel: &[u32; N],
        media: &[u32; N],
    ) {
        // Each vector to memory once, not once per lane.
        let ([ox, oy, oz], [dx, dy, dz]) = (o.to_arrays(), d.to_arrays());
        let tr = through.to_arrays();
        for i in lanes_of(bits) {
            self.ox.push(ox[i]);
            self.oy.push(oy[i]);
            self.oz.push(oz[i]);
            self.dx.push(dx[i]);
            self.dy.push(dy[i]);
            self.dz.push(dz[i]);
            self.weight.push(weight[i]);
            for (v, t) in self.through.iter_mut().zip(&tr) {
                v.push(t[i]);
            }
            self.time.push(time[i]);
            self.pixel.push(pixel[i]);
            self.media.push(media[i]);
        }
    }

    /// Chunk `c` (lanes `16c..16c+16`), with lanes past the end repeating the first ray.
    #[inline(always)]
    fn chunk<L: Lanes>(&self, c: usize) -> Chunk<L> {
        let start = c * N;
        let n = (self.len() - start).min(N);
        #[inline(always)]
        fn get<L: Lanes>(v: &[f32], start: usize, n: usize) -> L {
            let mut a = [v[start]; N];
            a[..n].copy_from_slice(&v[start..start + n]);
            L::from_array(a)
        }

        let mut pixel = [0u32; N];
        let mut media = [0u32; N];
        let mut time = [self.time[start]; N];
        time[..n].copy_from_slice(&self.time[start..start + n]);
        pixel[..n].copy_from_slice(&self.pixel[start..start + n]);
        media[..n].copy_from_slice(&self.media[start..start + n]);
        Chunk {
            o: V3::new(
                get(&self.ox, start, n),
                get(&self.oy, start, n),
                get(&self.oz, start, n),
            ),
            d: V3::new(
                get(&self.dx, start, n),
                get(&self.dy, start, n),
                get(&self.dz, start, n),
            ),
            weight: get(&self.weight, start, n),
            through: V3::new(
                get(&self.through[0], start, n),
                get(&self.through[1], start, n),
                get(&self.through[2], start, n),
            ),
            time,
            pixel,
            media,
            valid: L::Mask::from_bits((1 << n) - 1),
        }
    }
}

/// Per-thread scratch space, kept between tiles and frames.
#[derive(Default)]
pub struct Workspace {
    current: RayBatch,
    next: RayBatch,
    /// Index-of-refraction stacks the batch's rays carry; 0 is air.
    media: Vec<MediumStack>,
    /// [`Primary::Scene`]: the camera samples of the tile's pixels, `n` a pixel in a row.
    samples: Vec<CameraSample>,
    /// [`Primary::Scene`]: one sample's radiance per pixel of the strip, before it is
    /// added to the pixel's sum.
    scratch: Vec<Color>,
    /// Where the strip's samples are splatted with a reconstruction filter other than the
    /// pixel box (set by the caller around [`render_strip`]).
    pub(crate) splats: Option<Splats>,
    /// [`Primary::Rays`]: the camera rays to trace.
    pub rays: Vec<Ray>,
}

/// Eight rays of one depth.
struct Chunk<L: Lanes> {
    o: V3<L>,
    d: V3<L>,
    weight: L,
    /// [`RayBatch::through`].
    through: V3<L>,
    time: [f32; N],
    pixel: [u32; N],
    media: [u32; N],
    valid: L::Mask,
}

/// The closest hits of a chunk: `t` (infinite for a miss) and which primitive.
struct Hits<L: Lanes> {
    t: L,
    prim: [u32; N],
    part: [u32; N],
    uv: [(f32, f32); N],
    mask: L::Mask,
}

/// Surface data at the hits, world space (`SurfaceInteraction`, in lanes).
struct Surfaces<L: Lanes> {
    point: V3<L>,
    normal: V3<L>,
    shading_normal: V3<L>,
    pattern_point: V3<L>,
    /// Where shadow rays start (meshes lift it; elsewhere the point).
    shadow_point: V3<L>,
    /// Vertex colour (white but on meshes).
    tint: V3<L>,
    uv: [glam::Vec2; N],
}

#[inline(always)]
fn v3_lanes<L: Lanes>(a: &[Vec3; N]) -> V3<L> {
    V3::new(
        L::from_array(a.map(|v| v.x)),
        L::from_array(a.map(|v| v.y)),
        L::from_array(a.map(|v| v.z)),
    )
}

#[inline(always)]
fn lanes_of(mask: u32) -> impl Iterator<Item = usize> {
    (0..N).filter(move |i| mask >> i & 1 != 0)
}

#[inline(always)]
fn ray_of<L: Lanes>(o: &V3<L>, d: &V3<L>, i: usize) -> Ray {
    Ray::new(o.lane(i), d.lane(i))
}

/// Lane `i` of a chunk as a ray, at its time.
#[inline(always)]
fn chunk_ray<L: Lanes>(c: &Chunk<L>, i: usize) -> Ray {
    Ray {
        origin: c.o.lane(i),
        dir: c.d.lane(i),
        time: c.time[i],
    }
}

// ---- shape kernels: `geometry/*.rs` `intersect` and `surface`, sixteen rays at a time ----

/// `Sphere::intersect`: the nearest root in `(0, t_max)`, or infinity.
#[inline(always)]
fn sphere_t<L: Lanes>(o: V3<L>, d: V3<L>, a: L, center: Vec3, radius: f32, t_max: L) -> L {
    let r2 = L::splat(radius * radius);
    let f = o - V3::splat(center);
    let b = f.dot(d);
    let c = f.dot(f) - r2;
    let l = f - d.scale(b / a);
    let disc = a * (r2 - l.dot(l));
    let q = -(b + disc.sqrt().copysign(b));
    let (t0, t1) = (q / a, c / q);
    let ordered = t0.le(t1);
    let lo = L::select(ordered, t0, t1);
    let hi = L::select(ordered, t1, t0);
    let t = nearest_root(lo, hi, t_max);
    L::select(disc.gt(L::zero()), t, L::splat(f32::INFINITY))
}

/// `geometry::nearest_root`, infinity for none.
#[inline(always)]
fn nearest_root<L: Lanes>(t0: L, t1: L, t_max: L) -> L {
    let zero = L::zero();
    let ok0 = t0.gt(zero) & t0.lt(t_max);
    let ok1 = t1.gt(zero) & t1.lt(t_max);
    L::select(ok0, t0, L::select(ok1, t1, L::splat(f32::INFINITY)))
}

#[inline(always)]
fn plane_t<L: Lanes>(o: V3<L>, d: V3<L>, point: Vec3, normal: Vec3, t_max: L) -> L {
    let n = V3::splat(normal);
    let denom = d.dot(n);
    let t = (V3::splat(point) - o).dot(n) / denom;
    let ok = denom.ne(L::zero()) & t.gt(L::zero()) & t.lt(t_max);
    L::select(ok, t, L::splat(f32::INFINITY))
}

/// `x·c0 + y·c1 + z·c2`, glam's order; plus `c3` for points.
#[inline(always)]
fn apply<L: Lanes>(m: &Columns, v: V3<L>, point: bool) -> V3<L> {
    let [c0, c1, c2, c3] = m.c;
    let r = V3::splat(c0).scale(v.x) + V3::splat(c1).scale(v.y) + V3::splat(c2).scale(v.z);
    if point { r + V3::splat(c3) } else { r }
}

#[inline(always)]
fn to_object<L: Lanes>(p: &Option<Placement>, o: V3<L>, d: V3<L>) -> (V3<L>, V3<L>) {
    match p {
        None => (o, d),
        Some(p) => (
            apply(&p.object_from_world, o, true),
            apply(&p.object_from_world, d, false),
        ),
    }
}

/// One axis of `Cuboid::intersect`'s slab test: the near and far parameters, with an axis
/// the ray is parallel to decided by the origin (a function, not a closure, so that it
/// inlines into the `#[target_feature]` entry point).
#[inline(always)]
fn slab<L: Lanes>(o: L, d: L, lo: f32, hi: f32, ta: L, tb: L) -> (L, L) {
    let parallel = !d.ne(L::zero());
    let inside = o.ge(L::splat(lo)) & o.le(L::splat(hi));
    let (free, none) = (L::splat(f32::NEG_INFINITY), L::splat(f32::INFINITY));
    (
        L::select(parallel, L::select(inside, free, none), ta.min(tb)),
        L::select(parallel, L::select(inside, none, free), ta.max(tb)),
    )
}

#[inline(always)]
fn cuboid_t<L: Lanes>(o: V3<L>, d: V3<L>, min: Vec3, max: Vec3, t_max: L) -> L {
    let one = L::splat(1.0);
    let inv = V3::new(one / d.x, one / d.y, one / d.z);
    let ta = (V3::splat(min) - o) * inv;
    let tb = (V3::splat(max) - o) * inv;
    let (nx, fx) = slab(o.x, d.x, min.x, max.x, ta.x, tb.x);
    let (ny, fy) = slab(o.y, d.y, min.y, max.y, ta.y, tb.y);
    let (nz, fz) = slab(o.z, d.z, min.z, max.z, ta.z, tb.z);
    let t0 = nx.max(ny).max(nz);
    let t1 = fx.min(fy).min(fz);
    L::select(
        t0.gt(t1),
        L::splat(f32::INFINITY),
        nearest_root(t0, t1, t_max),
    )
}

const SIDE: f32 = 0.0;
const BASE_CAP: f32 = 1.0;
const TOP_CAP: f32 = 2.0;

/// `Cylinder::intersect`: `(t, part)`, infinity for none.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn cylinder_t<L: Lanes>(
    o: V3<L>,
    d: V3<L>,
    base: Vec3,
    axis: Vec3,
    radius: f32,
    height: f32,
    capped: bool,
    t_max: L,
) -> (L, L) {
    let zero = L::zero();
    let inf = L::splat(f32::INFINITY);
    let ax = V3::splat(axis);
    let r2 = L::splat(radius * radius);
    let h = L::splat(height);
    let q = o - V3::splat(base);
    let (qa, da) = (q.dot(ax), d.dot(ax));
    let q_perp = q - ax.scale(qa);
    let d_perp = d - ax.scale(da);
    let a = d_perp.dot(d_perp);
    let b = d_perp.dot(q_perp);
    let c = q_perp.dot(q_perp) - r2;
    // `solve_quadratic_half_b`
    let disc = b * b - a * c;
    let solvable = disc.gt(zero) & a.ne(zero);
    let sq = disc.sqrt();
    let qq = -(b + sq.copysign(b));
    let (t0, t1) = (qq / a, c / qq);
    let ordered = t0.le(t1);
    let lo = L::select(ordered, t0, t1);
    let hi = L::select(ordered, t1, t0);
    #[inline(always)]
    fn on_side<L: Lanes>(t: L, qa: L, da: L, h: L, t_max: L) -> L::Mask {
        let s = qa + t * da;
        t.gt(L::zero()) & t.lt(t_max) & s.ge(L::zero()) & s.le(h)
    }
    let ok_lo = solvable & on_side(lo, qa, da, h, t_max);
    let ok_hi = solvable & on_side(hi, qa, da, h, t_max);
    let mut best = L::select(ok_lo, lo, L::select(ok_hi, hi, t_max));
    let mut found = ok_lo | ok_hi;
    let mut part = L::splat(SIDE);
    if capped {
        let moving = da.ne(zero);
        for (s, id) in [(0.0, BASE_CAP), (height, TOP_CAP)] {
            let t = (L::splat(s) - qa) / da;
            let r = q_perp + d_perp.scale(t);
            let hit = moving & t.gt(zero) & t.lt(best) & r.dot(r).le(r2);
            best = L::select(hit, t, best);
            part = L::select(hit, L::splat(id), part);
            found = found | hit;
        }
    }
    (L::select(found, best, inf), part)
}

// ---- queries over the whole scene ----

/// The lanes of `m` whose unit direction `d` lies in `cone`.
#[inline(always)]
fn inside<L: Lanes>(d: V3<L>, cone: Cone, m: L::Mask) -> L::Mask {
    d.dot(V3::splat(cone.axis)).ge(L::splat(cone.cos)) & m
}

/// The closest hit of each valid lane.
#[inline(always)]
fn closest<L: Lanes>(
    job: &StripJob,
    c: &Chunk<L>,
    cones: Option<&[Option<Cone>]>,
    stats: &mut RayStats,
) -> Hits<L> {
    let inf = L::splat(f32::INFINITY);
    let mut part = [0u32; N];
    let mut uv = [(0.0, 0.0); N];
    if !job.compiled.brute_force {
        return closest_in_scene(job, c, stats);
    }
    let (o, d) = (c.o, c.d);
    let a = d.dot(d);
    let mut t = inf;
    let mut id = L::splat(-1.0);
    let mut parts = L::zero();
    let n_valid = c.valid.bits().count_ones() as u64;
    for (k, shape) in job.compiled.shapes.iter().enumerate() {
        // Rays from one apex (the eye) skip a primitive none of them can point at.
        if let Some(Some(cone)) = cones.map(|c| c[k])
            && !inside(d, cone, c.valid).any()
        {
            continue;
        }
        stats.traversal.primitive_tests += n_valid;
        let kf = L::splat(k as f32);
        match *shape {
            FastShape::Sphere { center, radius } => {
                let tt = sphere_t(o, d, a, center, radius, inf);
                let m = tt.lt(t);
                t = L::select(m, tt, t);
                id = L::select(m, kf, id);
            }
            FastShape::Plane { point, normal } => {
                let tt = plane_t(o, d, point, normal, inf);
                let m = tt.lt(t);
                t = L::select(m, tt, t);
                id = L::select(m, kf, id);
            }
            FastShape::Cuboid {
                min,
                max,
                placement,
            } => {
                let (lo, ld) = to_object(&placement, o, d);
                let tt = cuboid_t(lo, ld, min, max, inf);
                let m = tt.lt(t);
                t = L::select(m, tt, t);
                id = L::select(m, kf, id);
            }
            FastShape::Cylinder {
                base,
                axis,
                radius,
                height,
                capped,
            } => {
                let (tt, pp) = cylinder_t(o, d, base, axis, radius, height, capped, inf);
                let m = tt.lt(t);
                t = L::select(m, tt, t);
                id = L::select(m, kf, id);
                parts = L::select(m, pp, parts);
            }
            FastShape::Scalar => {
                let prim = &job.compiled.placed[k];
                let mut ta = t.to_array();
                let mut ida = id.to_array();
                let mut pa = parts.to_array();
                for i in lanes_of(c.valid.bits()) {
                    if let Some(h) = prim.intersect(&ray_of(&o, &d, i), ta[i]) {
                        ta[i] = h.t;
                        ida[i] = k as f32;
                        pa[i] = h.part as f32;
                        uv[i] = (h.u, h.v);
                    }
                }
                t = L::from_array(ta);
                id = L::from_array(ida);
                parts = L::from_array(pa);
            }
        }
    }
    let ida = id.to_array();
    let pa = parts.to_array();
    let mut prim = [u32::MAX; N];
    for i in 0..N {
        if ida[i] >= 0.0 {
            prim[i] = ida[i] as u32;
            part[i] = pa[i] as u32;
        }
    }
    Hits {
        t,
        prim,
        part,
        uv,
        mask: t.lt(inf) & c.valid,
    }
}

/// `Scene::intersect`'s rule for coincident surfaces: a lane whose closest hit is on a
/// transparent primitive takes an opaque surface within [`crate::scene::COINCIDENT`] of it
/// instead (a glass box flush on a floor), so both renderers resolve it alike.
#[inline(always)]
fn coincident<L: Lanes>(job: &StripJob, c: &Chunk<L>, hits: &mut Hits<L>, stats: &mut RayStats) {
    let scene = job.scene;
    let mut t = hits.t.to_array();
    let mut moved = false;
    for i in lanes_of(hits.mask.bits()) {
        // Most hits are on primitives the rule never looks beside: one table look-up,
        // before the lane becomes a ray.
        if !scene.near_opaque(hits.prim[i]) {
            continue;
        }
        let ray = chunk_ray(c, i);
        let near = scene.coincident_hit(
            &ray,
            hits.prim[i],
            t[i],
            f32::INFINITY,
            &mut stats.traversal,
        );
        if let Some((k, h)) = near {
            t[i] = h.t;
            hits.prim[i] = k;
            hits.part[i] = h.part;
            hits.uv[i] = (h.u, h.v);
            moved = true;
        }
    }
    if moved {
        hits.t = L::from_array(t);
    }
}

/// Which `active` lanes are blocked before `t_max` (`Scene::occluded`).
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn occluded<L: Lanes>(
    job: &StripJob,
    o: V3<L>,
    d: V3<L>,
    time: &[f32; N],
    t_max: L,
    active: L::Mask,
    cones: &[Option<Cone>],
    stats: &mut RayStats,
) -> L::Mask {
    let inf = L::splat(f32::INFINITY);
    if !job.compiled.brute_force {
        return occluded_in_scene(job, o, d, time, t_max, active, stats);
    }
    let a = d.dot(d);
    let mut blocked = L::Mask::from_bits(0);
    let n_active = active.bits().count_ones() as u64;
    for (k, shape) in job.compiled.shapes.iter().enumerate() {
        // Shadow rays all end at the light: skip a primitive outside their cone.
        if let Some(cone) = cones[k]
            && !inside(d, cone, active.and_not(blocked)).any()
        {
            continue;
        }
        stats.traversal.primitive_tests += n_active;
        let hit = match *shape {
            FastShape::Sphere { center, radius } => {
                sphere_t(o, d, a, center, radius, t_max).lt(inf)
            }
            FastShape::Plane { point, normal } => plane_t(o, d, point, normal, t_max).lt(inf),
            FastShape::Cuboid {
                min,
                max,
                placement,
            } => {
                let (lo, ld) = to_object(&placement, o, d);
                cuboid_t(lo, ld, min, max, t_max).lt(inf)
            }
            FastShape::Cylinder {
                base,
                axis,
                radius,
                height,
                capped,
            } => cylinder_t(o, d, base, axis, radius, height, capped, t_max)
                .0
                .lt(inf),
            FastShape::Scalar => {
                let prim = &job.compiled.placed[k];
                let tm = t_max.to_array();
                let mut bits = 0u32;
                for i in lanes_of(active.and_not(blocked).bits()) {
                    if prim.intersect(&ray_of(&o, &d, i), tm[i]).is_some() {
                        bits |= 1 << i;
                    }
                }
                L::Mask::from_bits(bits)
            }
        };
        blocked = blocked | (hit & active);
        if !active.and_not(blocked).any() {
            break; // every shadow ray of the chunk is blocked: any-hit is done
        }
    }
    blocked
}

/// The lanes of a chunk as rays, at their times.
#[inline(always)]
fn lane_rays<L: Lanes>(o: &V3<L>, d: &V3<L>, time: &[f32; N]) -> [Ray; N] {
    let ([ox, oy, oz], [dx, dy, dz]) = (o.to_arrays(), d.to_arrays());
    // A loop, not `array::from_fn`: that is compiled out of line, without the SIMD entry
    // point's target features.
    let mut rays = [Ray::new(Vec3::ZERO, Vec3::ZERO); N];
    for (i, r) in rays.iter_mut().enumerate() {
        *r = Ray {
            origin: Vec3::new(ox[i], oy[i], oz[i]),
            dir: Vec3::new(dx[i], dy[i], dz[i]),
            time: time[i],
        };
    }
    rays
}

/// Which lanes' stretch `(0, reach)` may cross the items' padded box (`Scene::entering`,
/// in lanes). A lane whose slab test meets a NaN enters: the set is the scalar test's or
/// larger, and a ray that enters but misses every item finds nothing, as if culled.
#[inline(always)]
fn entering_lanes<L: Lanes>(job: &StripJob, o: V3<L>, d: V3<L>, reach: L, m: L::Mask) -> L::Mask {
    let root = job.scene.root();
    if root.is_empty() {
        return L::Mask::from_bits(0);
    }
    let one = L::splat(1.0);
    let inv = V3::new(one / d.x, one / d.y, one / d.z);
    let ta = (V3::splat(root.min) - o) * inv;
    let tb = (V3::splat(root.max) - o) * inv;
    let near = (ta.x.min(tb.x).max(ta.y.min(tb.y)))
        .max(ta.z.min(tb.z))
        .max(L::zero());
    let far = (ta.x.max(tb.x).min(ta.y.max(tb.y)))
        .min(ta.z.max(tb.z))
        .min(reach);
    m.and_not(near.gt(far)) & reach.gt(L::zero())
}

/// The closest hits of a chunk of a large scene ([`Scene::intersect_packet`], its culling
/// in lanes): the planes by the plane kernel, each lane's walk bounded by its closest
/// plane and skipped when it misses the items' box, then the entering rays side by side
/// through the accelerator (a coherent packet through the wide BVH where they allow,
/// else a stream) and the scene's rules for what it found.
#[inline(always)]
fn closest_in_scene<L: Lanes>(job: &StripJob, c: &Chunk<L>, stats: &mut RayStats) -> Hits<L> {
    let scene = job.scene;
    let inf = L::splat(f32::INFINITY);
    let rays = lane_rays(&c.o, &c.d, &c.time);
    let n_valid = c.valid.bits().count_ones() as u64;
    let mut best: [Option<(u32, ShapeHit)>; N] = [None; N];
    let mut t = inf;
    for &(k, plane) in &job.compiled.planes {
        stats.traversal.primitive_tests += n_valid;
        match plane {
            Some((point, normal)) => {
                let tt = plane_t(c.o, c.d, point, normal, t);
                let m = tt.lt(t) & c.valid;
                t = L::select(m, tt, t);
                let ta = tt.to_array();
                for i in lanes_of(m.bits()) {
                    best[i] = Some((k, ShapeHit::at(ta[i])));
                }
            }
            None => {
                let prim = &scene.primitives[k as usize];
                let mut ta = t.to_array();
                for i in lanes_of(c.valid.bits()) {
                    if let Some(h) = prim.intersect(&rays[i], ta[i]) {
                        ta[i] = h.t;
                        best[i] = Some((k, h));
                    }
                }
                t = L::from_array(ta);
            }
        }
    }
    // One ulp past the plane, so that an item wins an exact tie (`intersect_packet`).
    let mut ra = t.to_array();
    for (r, b) in ra.iter_mut().zip(&best) {
        if b.is_some() {
            *r = f32::from_bits(r.to_bits() + 1);
        }
    }
    let reach = L::from_array(ra);
    let enter = entering_lanes(job, c.o, c.d, reach, c.valid);
    let mut e = crate::scene::Entering::new();
    for i in lanes_of(enter.bits()) {
        e.push(i, &rays[i], ra[i]);
    }
    scene.closest_entering(&rays, &e, Tracing::Auto, &mut best, &mut stats.traversal);
    let mut found = [None; N];
    scene.settle(
        &rays,
        &[f32::INFINITY; N],
        &best,
        &mut found,
        &mut stats.traversal,
    );
    let mut t = [f32::INFINITY; N];
    let mut prim = [u32::MAX; N];
    let mut part = [0u32; N];
    let mut uv = [(0.0, 0.0); N];
    for i in lanes_of(c.valid.bits()) {
        if let Some((k, hit)) = found[i] {
            t[i] = hit.t;
            prim[i] = k;
            part[i] = hit.part;
            uv[i] = (hit.u, hit.v);
        }
    }
    let t = L::from_array(t);
    Hits {
        t,
        prim,
        part,
        uv,
        mask: t.lt(inf) & c.valid,
    }
}

/// Which `active` lanes of a large scene are blocked before `t_max`
/// ([`Scene::occluded_packet`], its culling in lanes): the planes by the plane kernel,
/// then the lanes left that enter the items' box side by side through the accelerator
/// (shadow rays from neighbouring points to one light go as a packet where they are
/// coherent).
#[inline(always)]
fn occluded_in_scene<L: Lanes>(
    job: &StripJob,
    o: V3<L>,
    d: V3<L>,
    time: &[f32; N],
    t_max: L,
    active: L::Mask,
    stats: &mut RayStats,
) -> L::Mask {
    let scene = job.scene;
    let inf = L::splat(f32::INFINITY);
    let rays = lane_rays(&o, &d, time);
    let tm = t_max.to_array();
    let mut blocked = L::Mask::from_bits(0);
    for &(k, plane) in &job.compiled.planes {
        let still = active.and_not(blocked);
        // One test a ray until a plane blocks it, as the scalar query counts.
        stats.traversal.primitive_tests += still.bits().count_ones() as u64;
        let hit = match plane {
            Some((point, normal)) => plane_t(o, d, point, normal, t_max).lt(inf),
            None => {
                let prim = &scene.primitives[k as usize];
                let mut bits = 0u32;
                for i in lanes_of(still.bits()) {
                    if prim.intersect(&rays[i], tm[i]).is_some() {
                        bits |= 1 << i;
                    }
                }
                L::Mask::from_bits(bits)
            }
        };
        blocked = blocked | (hit & still);
    }
    let enter = entering_lanes(job, o, d, t_max, active.and_not(blocked));
    let mut e = crate::scene::Entering::new();
    for i in lanes_of(enter.bits()) {
        e.push(i, &rays[i], tm[i]);
    }
    let b = blocked.bits() | scene.any_entering(&rays, &e, Tracing::Auto, &mut stats.traversal);
    L::Mask::from_bits(scene.finite_blocked(&rays, b))
}

const _: () = assert!(N == crate::accel::wide::PACKET, "a chunk is one packet");

// ---- surfaces and materials ----

/// Surface data of the lanes in `m`, all hitting primitive `k` (`Primitive::interaction`).
#[inline(always)]
fn surface_of<L: Lanes>(
    job: &StripJob,
    c: &Chunk<L>,
    hits: &Hits<L>,
    k: u32,
    m: L::Mask,
    s: &mut Surfaces<L>,
) {
    let (o, d, t) = (c.o, c.d, hits.t);
    // Functions rather than closures throughout the kernels: a closure cannot be
    // `#[inline(always)]`, and one compiled out of line loses the AVX2 entry point's
    // target features, so every intrinsic inside becomes a call.
    #[inline(always)]
    fn merge<L: Lanes>(s: &mut Surfaces<L>, m: L::Mask, p: V3<L>, n: V3<L>, pp: V3<L>) {
        s.point = V3::select(m, p, s.point);
        s.normal = V3::select(m, n, s.normal);
        s.shading_normal = V3::select(m, n, s.shading_normal);
        s.pattern_point = V3::select(m, pp, s.pattern_point);
        s.shadow_point = V3::select(m, p, s.shadow_point);
    }
    let shape = if job.compiled.brute_force {
        job.compiled.shapes[k as usize]
    } else {
        FastShape::Scalar
    };
    match shape {
        FastShape::Sphere { center, radius } => {
            let c = V3::splat(center);
            let p = (o + d.scale(t)) - c;
            let n = p.div_lanes(p.dot(p).sqrt());
            let point = c + n.scale(L::splat(radius));
            merge(s, m, point, n, point);
        }
        FastShape::Plane { point, normal } => {
            let nn = V3::splat(normal);
            let p = o + d.scale(t);
            let p = p - nn.scale((p - V3::splat(point)).dot(nn));
            merge(s, m, p, nn, p);
        }
        FastShape::Cuboid {
            min,
            max,
            placement,
        } => {
            let (lo, ld) = to_object(&placement, o, d);
            let p = lo + ld.scale(t);
            // `Cuboid::surface`: the face the point is closest to, relative to the size.
            let size = max - min;
            let pc = [p.x, p.y, p.z];
            let mut best = L::splat(f32::INFINITY);
            let mut face = L::zero();
            for axis in 0..3 {
                let sz = L::splat(size[axis]);
                let to_min = (pc[axis] - L::splat(min[axis])).abs() / sz;
                let to_max = (pc[axis] - L::splat(max[axis])).abs() / sz;
                let m0 = to_min.lt(best);
                best = L::select(m0, to_min, best);
                face = L::select(m0, L::splat(2.0 * axis as f32), face);
                let m1 = to_max.lt(best);
                best = L::select(m1, to_max, best);
                face = L::select(m1, L::splat(2.0 * axis as f32 + 1.0), face);
            }
            let mut pn = [p.x, p.y, p.z];
            let mut nn = [L::zero(); 3];
            for axis in 0..3 {
                let lo_face = L::splat(2.0 * axis as f32);
                let is_min = face.ge(lo_face - L::splat(0.5)) & face.lt(lo_face + L::splat(0.5));
                let is_max = face.ge(lo_face + L::splat(0.5)) & face.lt(lo_face + L::splat(1.5));
                pn[axis] = L::select(is_min, L::splat(min[axis]), pn[axis]);
                pn[axis] = L::select(is_max, L::splat(max[axis]), pn[axis]);
                nn[axis] = L::select(is_min, L::splat(-1.0), nn[axis]);
                nn[axis] = L::select(is_max, L::splat(1.0), nn[axis]);
            }
            let p = V3::new(pn[0], pn[1], pn[2]);
            let n = V3::new(nn[0], nn[1], nn[2]);
            match placement {
                None => merge(s, m, p, n, p),
                Some(pl) => {
                    let wp = apply(&pl.world_from_object, p, true);
                    let wn = apply(&pl.normal_to_world, n, false).normalize();
                    merge(s, m, wp, wn, p);
                }
            }
        }
        FastShape::Cylinder {
            base,
            axis,
            radius,
            height,
            ..
        } => {
            let b = V3::splat(base);
            let ax = V3::splat(axis);
            let p = (o + d.scale(t)) - b;
            let sa = p.dot(ax);
            let radial = (p - ax.scale(sa)).normalize_or_zero();
            let side_p = (b + ax.scale(sa)) + radial.scale(L::splat(radius));
            let base_p = b + (p - ax.scale(sa));
            let top_p = base_p + ax.scale(L::splat(height));
            let part = L::from_array(hits.part.map(|p| p as f32));
            let is_side = part.lt(L::splat(0.5));
            let is_top = part.gt(L::splat(1.5));
            let point = V3::select(is_side, side_p, V3::select(is_top, top_p, base_p));
            let n = V3::select(is_side, radial, V3::select(is_top, ax, -ax));
            merge(s, m, point, n, point);
        }
        FastShape::Scalar => scalar_surfaces(job, c, hits, m, s),
    }
}

/// Surface data of the lanes in `m` by each lane's primitive's own scalar code
/// (`Primitive::interaction`): the shapes without a SIMD surface kernel, and every hit of
/// a large scene in one pass (its triangles are mostly one to a lane).
#[inline(always)]
fn scalar_surfaces<L: Lanes>(
    job: &StripJob,
    c: &Chunk<L>,
    hits: &Hits<L>,
    m: L::Mask,
    s: &mut Surfaces<L>,
) {
    let t = hits.t;
    let mut p = s.point.to_arrays();
    let mut n = s.normal.to_arrays();
    let mut sn = s.shading_normal.to_arrays();
    let mut pp = s.pattern_point.to_arrays();
    let mut sp = s.shadow_point.to_arrays();
    let mut tint = s.tint.to_arrays();
    let ta = t.to_array();
    for i in lanes_of(m.bits()) {
        let k = hits.prim[i];
        let hit = ShapeHit {
            t: ta[i],
            u: hits.uv[i].0,
            v: hits.uv[i].1,
            part: hits.part[i],
        };
        // A moving primitive in its placement at the ray's time.
        let si = job.scene.interaction_of(&chunk_ray(c, i), k, &hit);
        for a in 0..3 {
            p[a][i] = si.point[a];
            n[a][i] = si.normal[a];
            sn[a][i] = si.shading_normal[a];
            pp[a][i] = si.pattern_point[a];
            sp[a][i] = si.shadow_point[a];
            tint[a][i] = si.color[a];
        }
        s.uv[i] = si.uv;
    }
    s.point = V3::from_arrays(&p);
    s.normal = V3::from_arrays(&n);
    s.shading_normal = V3::from_arrays(&sn);
    s.pattern_point = V3::from_arrays(&pp);
    s.shadow_point = V3::from_arrays(&sp);
    s.tint = V3::from_arrays(&tint);
}

/// `a × b`, glam's order.
#[inline(always)]
fn cross<L: Lanes>(a: V3<L>, b: V3<L>) -> V3<L> {
    V3::new(
        a.y * b.z - b.y * a.z,
        a.z * b.x - b.z * a.x,
        a.x * b.y - b.x * a.y,
    )
}

/// A mesh triangle's corners and vertex attributes, gathered lane by lane.
struct TriangleLanes {
    corner: [[[f32; N]; 3]; 3],
    normal: [[[f32; N]; 3]; 3],
    uv: [[[f32; N]; 2]; 3],
    color: [[[f32; N]; 3]; 3],
    /// Lanes whose mesh has vertex normals, uvs, colours.
    normals: u32,
    uvs: u32,
    colors: u32,
}

/// Surface data of the lanes in `m` of a large scene, sixteen at a time where the shape
/// allows: the lanes whose primitive is a mesh triangle in world space (no transform,
/// placement or pattern space of its own: `mesh::surface_of_triangle`) gather its corners
/// and vertex attributes one by one, those on a plane without a transform (`Plane::surface`)
/// its point and normal, and compute in lanes in the scalar code's order of operations;
/// the other lanes go through [`scalar_surfaces`].
#[inline(always)]
fn lane_surfaces<L: Lanes>(
    job: &StripJob,
    c: &Chunk<L>,
    hits: &Hits<L>,
    m: L::Mask,
    s: &mut Surfaces<L>,
) {
    let scene = job.scene;
    let mut g = TriangleLanes {
        corner: [[[0.0; N]; 3]; 3],
        normal: [[[0.0; N]; 3]; 3],
        uv: [[[0.0; N]; 2]; 3],
        color: [[[0.0; N]; 3]; 3],
        normals: 0,
        uvs: 0,
        colors: 0,
    };
    let mut tri = 0u32;
    let (mut plane_bits, mut plane_point, mut plane_normal) =
        (0u32, [Vec3::ZERO; N], [Vec3::ZERO; N]);
    for i in lanes_of(m.bits()) {
        let k = hits.prim[i] as usize;
        let t = match scene.primitives.get(k) {
            Some(Primitive {
                shape: Shape::MeshTriangle(t),
                transform: None,
                ..
            }) => t,
            Some(Primitive {
                shape: Shape::Plane(pl),
                transform: None,
                ..
            }) => {
                plane_bits |= 1 << i;
                (plane_point[i], plane_normal[i]) = (pl.point, pl.normal);
                continue;
            }
            _ => continue,
        };
        let mesh = &t.mesh;
        if t.placement.is_some() || mesh.pattern_from_mesh.is_some() {
            continue;
        }
        tri |= 1 << i;
        let vs = mesh.triangles[t.index as usize].map(|v| v as usize);
        for (j, &v) in vs.iter().enumerate() {
            let p = mesh.positions[v];
            for a in 0..3 {
                g.corner[j][a][i] = p[a];
            }
            if let Some(n) = mesh.normals.get(v) {
                for a in 0..3 {
                    g.normal[j][a][i] = n[a];
                }
            }
            if let Some(uv) = mesh.uvs.get(v) {
                g.uv[j][0][i] = uv.x;
                g.uv[j][1][i] = uv.y;
            }
            if let Some(col) = mesh.colors.get(v) {
                for a in 0..3 {
                    g.color[j][a][i] = col[a];
                }
            }
        }
        g.normals |= (!mesh.normals.is_empty() as u32) << i;
        g.uvs |= (!mesh.uvs.is_empty() as u32) << i;
        g.colors |= (!mesh.colors.is_empty() as u32) << i;
    }
    let rest = m.bits() & !tri & !plane_bits;
    if rest != 0 {
        scalar_surfaces(job, c, hits, L::Mask::from_bits(rest), s);
    }
    if plane_bits != 0 {
        let pm = L::Mask::from_bits(plane_bits);
        let (point, normal) = (v3_lanes(&plane_point), v3_lanes(&plane_normal));
        let p = c.o + c.d.scale(hits.t);
        let p = p - normal.scale((p - point).dot(normal));
        s.point = V3::select(pm, p, s.point);
        s.normal = V3::select(pm, normal, s.normal);
        s.shading_normal = V3::select(pm, normal, s.shading_normal);
        s.pattern_point = V3::select(pm, p, s.pattern_point);
        s.shadow_point = V3::select(pm, p, s.shadow_point);
        s.tint = V3::select(pm, V3::splat(Vec3::ONE), s.tint);
        for i in lanes_of(plane_bits) {
            s.uv[i] = glam::Vec2::ZERO;
        }
    }
    if tri == 0 {
        return;
    }
    let tm = L::Mask::from_bits(tri);
    let (u, v) = (
        L::from_array(hits.uv.map(|h| h.0)),
        L::from_array(hits.uv.map(|h| h.1)),
    );
    let one = L::splat(1.0);
    let w = one - u - v;
    let [c0, c1, c2] = g.corner.map(|a| V3::from_arrays(&a));
    let (e1, e2) = (c1 - c0, c2 - c0);
    // From barycentrics, not o + t·d, as the scalar code.
    let point = c0 + e1.scale(u) + e2.scale(v);
    let mut normal = cross(e1, e2).normalize();
    let mut shading = normal;
    let mut shadow = point;
    let has_n = L::Mask::from_bits(g.normals);
    if has_n.any() {
        let n = g.normal.map(|a| V3::from_arrays(&a));
        let flip = has_n & normal.dot(n[0] + n[1] + n[2]).lt(L::zero());
        normal = V3::select(flip, -normal, normal);
        // `normalize_or(normal)`.
        let sn = n[0].scale(w) + n[1].scale(u) + n[2].scale(v);
        let rcp = one / sn.dot(sn).sqrt();
        let ok = rcp.is_finite() & rcp.gt(L::zero());
        shading = V3::select(has_n, V3::select(ok, sn.scale(rcp), normal), normal);
        // Hanika's terminator offset where the ray meets the front.
        let front = has_n & c.d.dot(normal).lt(L::zero());
        if front.any() {
            let b = [w, u, v];
            let cs = [c0, c1, c2];
            let mut shift = V3::new(L::zero(), L::zero(), L::zero());
            for j in 0..3 {
                let nk = n[j].normalize_or_zero();
                let below = (point - cs[j]).dot(nk).min(L::zero());
                shift = shift - nk.scale(below * b[j]);
            }
            shadow = V3::select(front, point + shift, point);
        }
    }
    let huv = g.uvs;
    if huv != 0 {
        let [a, b, cc] = g.uv.map(|x| [L::from_array(x[0]), L::from_array(x[1])]);
        let uu = (a[0] * w + b[0] * u + cc[0] * v).to_array();
        let vv = (a[1] * w + b[1] * u + cc[1] * v).to_array();
        for i in lanes_of(tri & huv) {
            s.uv[i] = glam::Vec2::new(uu[i], vv[i]);
        }
    }
    let (ua, va) = (u.to_array(), v.to_array());
    for i in lanes_of(tri & !huv) {
        s.uv[i] = glam::Vec2::new(ua[i], va[i]);
    }
    let mut tint = V3::splat(Vec3::ONE);
    if g.colors != 0 {
        let [a, b, cc] = g.color.map(|x| V3::from_arrays(&x));
        let mixed = a.scale(w) + b.scale(u) + cc.scale(v);
        tint = V3::select(L::Mask::from_bits(g.colors), mixed, tint);
    }
    s.point = V3::select(tm, point, s.point);
    s.normal = V3::select(tm, normal, s.normal);
    s.shading_normal = V3::select(tm, shading, s.shading_normal);
    s.pattern_point = V3::select(tm, point, s.pattern_point);
    s.shadow_point = V3::select(tm, shadow, s.shadow_point);
    s.tint = V3::select(tm, tint, s.tint);
}

/// `Pattern::color_at` at `p` with normal `n`.
#[inline(always)]
fn pattern_color<L: Lanes>(pat: &Pattern, p: V3<L>, n: V3<L>) -> V3<L> {
    let [c0, c1] = pat.colors;
    if matches!(pat.kind, PatternKind::Solid | PatternKind::Texture) {
        return V3::splat(c0);
    }
    let size = L::splat(pat.size);
    let q = (p - n.scale(L::splat(pat.size * 1e-4))).div_lanes(size);
    // `cell.rem_euclid(2.0) >= 1.0` for the whole numbers these cells are.
    #[inline(always)]
    fn pick<L: Lanes>(cell: L, c0: Vec3, c1: Vec3) -> V3<L> {
        let two = L::splat(2.0);
        let r = cell - two * (cell / two).floor();
        V3::select(r.ge(L::splat(1.0)), V3::splat(c1), V3::splat(c0))
    }
    match pat.kind {
        PatternKind::Checker => pick(q.x.floor() + q.y.floor() + q.z.floor(), c0, c1),
        PatternKind::Stripes => pick(q.x.floor(), c0, c1),
        PatternKind::Rings => pick((q.x * q.x + q.z * q.z).sqrt().floor(), c0, c1),
        PatternKind::Gradient => {
            let f = q.x - q.x.floor();
            let one = L::splat(1.0);
            V3::splat(c0).scale(one - f) + V3::splat(c1).scale(f)
        }
        PatternKind::Solid | PatternKind::Texture => V3::splat(c0),
    }
}

/// The material's numbers per lane.
struct MaterialLanes<L: Lanes> {
    color: V3<L>,
    ambient: L,
    diffuse: L,
    specular: L,
    shininess: L,
    reflection: L,
    transmission: L,
    ior: L,
    emission: V3<L>,
}

#[inline(always)]
fn merge_material<L: Lanes>(
    m: L::Mask,
    mat: &Material,
    s: &Surfaces<L>,
    out: &mut MaterialLanes<L>,
) {
    #[inline(always)]
    fn sel<L: Lanes>(m: L::Mask, v: f32, old: L) -> L {
        L::select(m, L::splat(v), old)
    }
    // `Material::surface_color`: the pattern (an image by uv, lane by lane) times the tint.
    let color = if mat.pattern.texture.is_some() && mat.pattern.kind == PatternKind::Texture {
        let mut c = [Vec3::ZERO; N];
        for i in lanes_of(m.bits()) {
            let (p, n) = (s.pattern_point.lane(i), s.normal.lane(i));
            c[i] = mat.pattern.color_at_uv(p, n, s.uv[i]);
        }
        v3_lanes(&c)
    } else {
        pattern_color(&mat.pattern, s.pattern_point, s.normal)
    };
    out.color = V3::select(m, color * s.tint, out.color);
    out.ambient = sel(m, mat.ambient, out.ambient);
    out.diffuse = sel(m, mat.diffuse, out.diffuse);
    out.specular = sel(m, mat.specular, out.specular);
    out.shininess = sel(m, mat.shininess, out.shininess);
    out.reflection = sel(m, mat.reflection, out.reflection);
    out.transmission = sel(m, mat.transmission, out.transmission);
    out.ior = sel(m, mat.ior, out.ior);
    out.emission = V3::select(m, V3::splat(mat.emission), out.emission);
}

// ---- the integrator ----

/// Where a chunk's radiance goes: set on the primary pass, added afterwards.
#[inline(always)]
fn deposit<L: Lanes>(out: &mut [Color], c: &Chunk<L>, mask: L::Mask, color: V3<L>, set: bool) {
    let w = c.weight.to_array();
    let [r, g, b] = color.to_arrays();
    for i in lanes_of(mask.bits()) {
        let v = Color::new(r[i], g[i], b[i]);
        let px = &mut out[c.pixel[i] as usize];
        if set {
            *px = v;
        } else {
            *px += v * w[i];
        }
    }
}

/// Traces one chunk at `depth`: its local light goes to `out`, its children to `next`.
#[inline(always)]
fn trace_chunk<L: Lanes>(
    job: &StripJob,
    c: &Chunk<L>,
    depth: u32,
    shared_apex: bool,
    ws: &mut Workspace,
    out: &mut [Color],
    stats: &mut RayStats,
) {
    let (next, media) = (&mut ws.next, &mut ws.media);
    let scene = job.scene;
    let settings = &scene.settings;
    let set = depth == 0;
    // Primary rays from the eye (a pinhole) share it: cull by its cones.
    let cones = shared_apex.then_some(job.eye_cones);
    let mut hits = closest(job, c, cones, stats);
    let d = c.d;
    let flags = &job.compiled.features;
    // Brute force needs the rule here; the accelerator's packets apply it themselves
    // (`Scene::intersect_packet`).
    if flags.transparent && job.compiled.brute_force {
        coincident(job, c, &mut hits, stats);
    }
    // A visible area light in front of the closest hit: the ray sees its colour and ends
    // there (`Scene::light_seen`, lane by lane).
    let mut seen = L::Mask::from_bits(0);
    let mut seen_color = V3::splat(Vec3::ZERO);
    let mut seen_t = hits.t;
    if flags.visible_lights && job.view == View::Shaded {
        let ta = hits.t.to_array();
        let mut col = [Vec3::ZERO; N];
        let mut tl = ta;
        let mut bits = 0;
        for i in lanes_of(c.valid.bits()) {
            if let Some((_, color, t)) = scene.light_seen(&chunk_ray(c, i), ta[i]) {
                bits |= 1 << i;
                col[i] = color;
                tl[i] = t;
            }
        }
        seen = L::Mask::from_bits(bits);
        seen_color = v3_lanes(&col);
        seen_t = L::from_array(tl);
        hits.mask = hits.mask.and_not(seen);
    }
    // What Beer–Lambert leaves of this ray's radiance: its ancestors' factor times its own
    // over its length in the medium it travels in (`Whitted::absorb`).
    let through = if flags.absorption {
        let tl = L::select(seen, seen_t, hits.t).to_array();
        let mut f = [Vec3::ONE; N];
        for i in lanes_of(c.valid.bits()) {
            let inside = media[c.media[i] as usize].innermost();
            if let Some(sigma) = inside.and_then(|o| scene.absorption_of(o)) {
                f[i] = transmittance(sigma, tl[i]);
            }
        }
        c.through * v3_lanes(&f)
    } else {
        c.through
    };
    let miss = c.valid.and_not(hits.mask).and_not(seen);
    if miss.any() {
        let bg = match job.view {
            View::Shaded => settings.background,
            _ => Color::ZERO,
        };
        deposit(out, c, miss, V3::splat(bg) * through, set);
    }
    if seen.any() {
        deposit(out, c, seen, seen_color * through, set);
    }
    if !hits.mask.any() {
        return;
    }

    // Surfaces and materials, once per distinct primitive / material in the chunk.
    let zero3 = V3::new(L::zero(), L::zero(), L::zero());
    let mut s = Surfaces {
        point: zero3,
        normal: zero3,
        shading_normal: zero3,
        pattern_point: zero3,
        shadow_point: zero3,
        tint: V3::splat(Vec3::ONE),
        uv: [glam::Vec2::ZERO; N],
    };
    let mut mat = MaterialLanes {
        color: zero3,
        ambient: L::zero(),
        diffuse: L::zero(),
        specular: L::zero(),
        shininess: L::zero(),
        reflection: L::zero(),
        transmission: L::zero(),
        ior: L::splat(1.0),
        emission: zero3,
    };
    let shaded = job.view == View::Shaded;
    let mut todo = hits.mask.bits();
    if !job.compiled.brute_force {
        // A large scene: every surface lane by lane in one pass, then the materials once
        // per distinct material (a mesh's lanes are mostly as many triangles).
        lane_surfaces(job, c, &hits, hits.mask, &mut s);
        let material = hits.prim.map(|k| {
            scene
                .primitives
                .get(k as usize)
                .map_or(u32::MAX, |p| p.material)
        });
        while shaded && todo != 0 {
            let k = material[todo.trailing_zeros() as usize];
            let mut bits = 0u32;
            for (i, &mi) in material.iter().enumerate() {
                bits |= ((mi == k) as u32) << i;
            }
            bits &= todo;
            todo &= !bits;
            let m = L::Mask::from_bits(bits);
            merge_material(m, &scene.materials[k as usize], &s, &mut mat);
        }
    } else {
        while todo != 0 {
            let k = hits.prim[todo.trailing_zeros() as usize];
            // Branch-free over all lanes, so the compiler makes it one vector compare.
            let mut bits = 0u32;
            for i in 0..N {
                bits |= ((hits.prim[i] == k) as u32) << i;
            }
            bits &= todo;
            todo &= !bits;
            let m = L::Mask::from_bits(bits);
            surface_of(job, c, &hits, k, m, &mut s);
            if shaded {
                // Once per primitive (not per distinct material): the masks are disjoint, so
                // a material shared by two primitives just merges twice.
                let material = scene.primitives[k as usize].material;
                merge_material(m, &scene.materials[material as usize], &s, &mut mat);
            }
        }
    }

    if job.view != View::Shaded {
        let color = match job.view {
            View::Normals => {
                let half = V3::splat(Vec3::splat(0.5));
                s.normal * half + half
            }
            _ => {
                // Depth: 1 at the eye, fading with distance in units of the view distance.
                let f =
                    L::splat(1.0) / (L::splat(1.0) + hits.t / L::splat(job.camera.view_distance));
                V3::new(f, f, f)
            }
        };
        deposit(out, c, hits.mask, color, set);
        return;
    }

    let zero = L::zero();
    let hit = hits.mask;
    let entering = d.dot(s.normal).lt(zero);
    let n_geo = V3::select(entering, s.normal, -s.normal);
    let n_shade = V3::select(entering, s.shading_normal, -s.shading_normal);
    let v = -d;
    let mut color = (mat.color * V3::splat(settings.ambient)).scale(mat.ambient);
    if flags.emission {
        color = color + mat.emission;
    }
    let spawn_scale = scene.spawn_scale();
    let p_out = offset_origin(s.shadow_point, n_geo, spawn_scale);
    let at = Shading {
        p_out,
        n_geo,
        n_shade,
        v,
        hit,
        time: c.time,
    };

    for (li, light) in scene.lights.iter().enumerate() {
        let Light::Point(l) = light;
        let to = V3::splat(l.position) - s.point;
        let distance = to.dot(to).sqrt();
        let seen = hit & distance.gt(zero) & distance.is_finite();
        let scale = match l.falloff {
            Falloff::None => L::splat(1.0),
            Falloff::Linear => L::splat(1.0) / distance,
            Falloff::Quadratic => L::splat(1.0) / (distance * distance),
        };
        let sample = LightLanes {
            dir: to.div_lanes(distance),
            distance,
            intensity: V3::splat(l.color).scale(scale),
            seen,
        };
        let cones = if job.compiled.brute_force {
            &job.compiled.light_cones[li][..]
        } else {
            &[]
        };
        add_light(job, &at, &mat, &sample, cones, stats, &mut color);
    }
    if !scene.extended_lights.is_empty() {
        // `ExtendedLight::sample` lane by lane, the jitter drawn as the reference draws it:
        // from a stream seeded by the incoming ray's bits, two numbers per sample.
        let mut rng: [Rng; N] = std::array::from_fn(|i| Rng::new(ray_hash(&chunk_ray(c, i))));
        let point = s.point.to_arrays();
        for (k, l) in scene.extended_lights.iter().enumerate() {
            for n in 0..l.samples() {
                let mut dir = [[0.0f32; N]; 3];
                let mut distance = [1.0f32; N];
                let mut intensity = [[0.0f32; N]; 3];
                let mut bits = 0u32;
                for i in lanes_of(hit.bits()) {
                    let jitter = (rng[i].next_f32(), rng[i].next_f32());
                    let p = Vec3::new(point[0][i], point[1][i], point[2][i]);
                    if let Some(ls) = l.sample(p, n, jitter) {
                        bits |= 1 << i;
                        for a in 0..3 {
                            dir[a][i] = ls.dir[a];
                            intensity[a][i] = ls.intensity[a];
                        }
                        distance[i] = ls.distance;
                    }
                }
                if bits == 0 {
                    continue;
                }
                let sample = LightLanes {
                    dir: V3::from_arrays(&dir),
                    distance: L::from_array(distance),
                    intensity: V3::from_arrays(&intensity),
                    seen: L::Mask::from_bits(bits),
                };
                let cones = if job.compiled.brute_force {
                    &job.compiled.extended_cones[k][..]
                } else {
                    &[]
                };
                add_light(job, &at, &mat, &sample, cones, stats, &mut color);
            }
        }
    }
    deposit(out, c, hit, color * through, set);

    // Children: the refracted ray (Snell, with the index stack) and the mirror ray.
    let max_depth = settings.max_depth;
    let mut k_r = mat.reflection;
    if flags.fresnel {
        // An opaque dielectric: only its reflectance changes with the angle.
        let cos = (-d.dot(n_shade)).to_array();
        let mut kr = k_r.to_array();
        for i in lanes_of(hit.bits()) {
            let m = material_of(scene, hits.prim[i]);
            if m.fresnel != FresnelMode::Off && m.transmission <= 0.0 {
                let n1 = media[c.media[i] as usize].current_ior();
                kr[i] = fresnel(m.fresnel, cos[i], n1, m.ior);
            }
        }
        k_r = L::from_array(kr);
    }
    let transparent = hit & mat.transmission.gt(zero);
    if transparent.any() {
        let mut eta = [1.0f32; N];
        let mut inner = [0u32; N];
        let ior = mat.ior.to_array();
        let ent = entering.bits();
        let nrm = V3::select(d.dot(n_shade).lt(zero), n_shade, n_geo);
        // `optics::refract`
        let cos_i = -nrm.dot(d);
        let mut k_t = mat.transmission;
        let (mut kr, mut kt) = (k_r.to_array(), k_t.to_array());
        let cos = cos_i.to_array();
        for i in lanes_of(transparent.bits()) {
            let stack = media[c.media[i] as usize];
            let object = scene.primitives[hits.prim[i] as usize].object;
            let (n1, n2, next_stack) = stack.cross(object, ior[i], ent >> i & 1 != 0);
            eta[i] = n1 / n2;
            inner[i] = if next_stack == stack {
                c.media[i]
            } else {
                media.push(next_stack);
                media.len() as u32 - 1
            };
            if flags.fresnel {
                let m = material_of(scene, hits.prim[i]);
                if m.fresnel != FresnelMode::Off {
                    let f = fresnel(m.fresnel, cos[i], n1, n2);
                    kr[i] = f;
                    kt[i] = m.transmission * (1.0 - f);
                }
            }
        }
        if flags.fresnel {
            k_r = L::from_array(kr);
            k_t = L::from_array(kt);
        }
        let eta = L::from_array(eta);
        let k = L::splat(1.0) + eta * eta * (cos_i * cos_i - L::splat(1.0));
        let tir = transparent & k.lt(zero);
        let through_ok = transparent.and_not(tir) & worth_tracing(c.weight * k_t);
        if through_ok.any() && depth < max_depth && next.len() < next.limit {
            let dir = (d.scale(eta) + nrm.scale(eta * cos_i - k.sqrt())).normalize();
            let origin = offset_origin(s.point, -n_geo, spawn_scale);
            let w = (c.weight * k_t).to_array();
            stats.refracted += through_ok.bits().count_ones() as u64;
            let bits = through_ok.bits();
            next.push_lanes(bits, &origin, &dir, &w, &through, &c.time, &c.pixel, &inner);
        }
        k_r = L::select(tir, k_r + k_t, k_r);
    }
    let mirror = hit & k_r.gt(zero) & worth_tracing(c.weight * k_r);
    if mirror.any() && depth < max_depth && next.len() < next.limit {
        // `optics::reflect`, about the geometric normal if the shading one sent it inside.
        #[inline(always)]
        fn reflect<L: Lanes>(d: V3<L>, n: V3<L>) -> V3<L> {
            d - n.scale(L::splat(2.0) * d.dot(n))
        }
        let dir = reflect(d, n_shade);
        let dir = V3::select(dir.dot(n_geo).le(zero), reflect(d, n_geo), dir);
        let w = (c.weight * k_r).to_array();
        stats.reflected += mirror.bits().count_ones() as u64;
        let bits = mirror.bits();
        next.push_lanes(
            bits, &p_out, &dir, &w, &through, &c.time, &c.pixel, &c.media,
        );
    }
}

/// The material of primitive `k`.
#[inline(always)]
fn material_of(scene: &Scene, k: u32) -> &Material {
    &scene.materials[scene.primitives[k as usize].material as usize]
}

/// Where a chunk's hits are shaded from, for [`add_light`].
struct Shading<L: Lanes> {
    /// Where shadow rays start.
    p_out: V3<L>,
    /// The geometric and shading normals, turned to face the incoming ray.
    n_geo: V3<L>,
    n_shade: V3<L>,
    /// Towards the eye (or the previous hit).
    v: V3<L>,
    hit: L::Mask,
    /// The rays' times, which their shadow rays keep.
    time: [f32; N],
}

/// A light sample per lane ([`crate::shading::LightSample`]); `seen` clears the lanes for
/// which nothing arrives (at the light, outside a spot's cone).
struct LightLanes<L: Lanes> {
    dir: V3<L>,
    distance: L,
    intensity: V3<L>,
    seen: L::Mask,
}

/// One light sample at the chunk's hits: the shadow rays (opaque in SIMD, or through
/// transparent surfaces lane by lane by the reference's `Whitted::shadow`) and the Phong
/// terms of the lanes it reaches, added to `color`.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn add_light<L: Lanes>(
    job: &StripJob,
    at: &Shading<L>,
    mat: &MaterialLanes<L>,
    light: &LightLanes<L>,
    cones: &[Option<Cone>],
    stats: &mut RayStats,
    color: &mut V3<L>,
) {
    let zero = L::zero();
    let (dir, n_shade) = (light.dir, at.n_shade);
    // A light behind the geometric surface would only reach it through the solid.
    let facing = (at.hit & light.seen)
        .and_not(at.n_geo.dot(dir).le(zero))
        .and_not(n_shade.dot(dir).le(zero));
    if !facing.any() {
        return;
    }
    stats.shadow += facing.bits().count_ones() as u64;
    let mut intensity = light.intensity;
    let lit = if job.scene.settings.transparent_shadows {
        let whitted = crate::render::Whitted::new(job.scene);
        let dist = light.distance.to_array();
        let mut f = [[1.0f32; N]; 3];
        let mut bits = 0u32;
        for i in lanes_of(facing.bits()) {
            let ray = Ray {
                time: at.time[i],
                ..ray_of(&at.p_out, &dir, i)
            };
            if let Some(t) = whitted.shadow(&ray, dist[i], stats) {
                bits |= 1 << i;
                for a in 0..3 {
                    f[a][i] = t[a];
                }
            }
        }
        intensity = intensity * V3::from_arrays(&f);
        L::Mask::from_bits(bits)
    } else {
        let blocked = occluded(
            job,
            at.p_out,
            dir,
            &at.time,
            light.distance,
            facing,
            cones,
            stats,
        );
        facing.and_not(blocked)
    };
    if !lit.any() {
        return;
    }
    // `phong_light`
    let n_dot_l = n_shade.dot(dir);
    let r = n_shade.scale(L::splat(2.0) * n_dot_l) - dir;
    let r_dot_v = r.dot(at.v).max(zero);
    let has_spec = lit & mat.specular.gt(zero) & r_dot_v.gt(zero);
    let mut spec = zero;
    if has_spec.any() {
        let (ks, base, exp) = (
            mat.specular.to_array(),
            r_dot_v.to_array(),
            mat.shininess.to_array(),
        );
        let mut sa = [0.0f32; N];
        for i in lanes_of(has_spec.bits()) {
            sa[i] = ks[i] * base[i].powf(exp[i]);
        }
        spec = L::from_array(sa);
    }
    let diffuse = (intensity * mat.color).scale(mat.diffuse * n_dot_l);
    let specular = intensity.scale(spec);
    *color = V3::select(lit, *color + (diffuse + specular), *color);
}

/// Secondary rays a tile may trace, per pixel, over all depths: where surfaces add light
/// (`reflection + transmission` > 1) the ray tree is not bounded by
/// [`crate::render::integrator::MIN_RAY_WEIGHT`] alone. The reference bounds it per sample
/// instead (`MAX_TREE_RAYS`), so the two differ only in such scenes.
const TILE_RAYS_PER_PIXEL: usize = 256;

/// Lanes whose child ray, of weight `w` in its pixel, is traced: as the reference prunes
/// (`integrator::MIN_RAY_WEIGHT`).
#[inline(always)]
fn worth_tracing<L: Lanes>(w: L) -> L::Mask {
    w.ge(L::splat(crate::render::integrator::MIN_RAY_WEIGHT))
}

/// Renders rows `job.y0..job.y1` into `out` (those rows, row-major).
///
/// Every wavefront of the strip goes through the one call of [`trace_wave`] below, so that
/// the integrator ([`trace_chunk`], inlined into each ISA's kernel) is compiled once per
/// lane kind rather than once per way of making camera rays.
#[inline(always)]
pub fn render_strip<L: Lanes>(job: &StripJob, ws: &mut Workspace, out: &mut [Color]) -> RayStats {
    let mut stats = RayStats::default();
    let end = job.x0 + job.width;
    let scene = job.scene;
    let s = &scene.settings;
    let mut splats = ws.splats.take();
    let dims = scene.sample_dims();
    // One sample a pixel without a lens or a shutter: every sampler puts it at the pixel's
    // centre, where the jitter path puts its ray by the same arithmetic (no samples drawn).
    let primary = match job.primary {
        Primary::Scene if s.samples <= 1 && splats.is_none() && !dims.lens && !dims.time => {
            Primary::Jitter(0.5, 0.5)
        }
        p => p,
    };
    let n = match primary {
        Primary::Scene => s.samples.max(1),
        _ => 1,
    };
    let mut scratch = std::mem::take(&mut ws.scratch);
    let mut x0 = job.x0;
    // [`Primary::Rays`]: one wavefront over the list, the strip's columns unused.
    let mut list = primary == Primary::Rays;
    while x0 < end || list {
        list = false;
        let x1 = match primary {
            Primary::Rays => end,
            _ => (x0 + TILE_W).min(end),
        };
        if primary == Primary::Scene {
            gather_samples(job, ws, (x0, x1), n);
            scratch.resize(out.len(), Color::ZERO);
        }
        for k in 0..n as usize {
            let (source, target) = match primary {
                Primary::Jitter(sx, sy) => (Source::Tile(x0, x1, Film::Jitter(sx, sy)), &mut *out),
                Primary::Rays => (Source::List, &mut *out),
                Primary::Scene => {
                    let lens = scene.camera.has_lens() || scene.sample_dims().time;
                    let film = Film::Sample {
                        k,
                        n: n as usize,
                        lens,
                    };
                    (Source::Tile(x0, x1, film), &mut scratch[..])
                }
            };
            trace_wave::<L>(job, ws, target, source, &mut stats);
            if primary == Primary::Scene {
                add_sample(
                    job,
                    ws,
                    (x0, x1),
                    (k, n as usize),
                    &scratch,
                    out,
                    splats.as_mut(),
                );
            }
        }
        if primary == Primary::Scene && splats.is_none() {
            // `render_pixel`: the sum (from zero, which adds nothing) over the count.
            for y in job.y0..job.y1 {
                let row = ((y - job.y0) * job.width) as usize;
                for p in &mut out[row + (x0 - job.x0) as usize..row + (x1 - job.x0) as usize] {
                    *p /= n as f32;
                }
            }
        }
        x0 = x1;
    }
    ws.scratch = scratch;
    ws.splats = splats;
    stats
}

/// Where one pass over a tile puts its primary rays.
#[derive(Clone, Copy)]
enum Film {
    /// The same offset in every pixel, through [`StripJob::camera`].
    Jitter(f32, f32),
    /// Sample `k` of each pixel from `Workspace::samples` (`n` a pixel); through the
    /// scene's camera lane by lane when it has a lens or a shutter (`lens`).
    Sample { k: usize, n: usize, lens: bool },
}

/// Where a wavefront's camera rays come from.
#[derive(Clone, Copy)]
enum Source {
    /// The pixels of the strip's columns `[x0, x1)`, placed by the film.
    Tile(u32, u32, Film),
    /// [`Workspace::rays`], ray `k`'s radiance to `out[k]` ([`Primary::Rays`]).
    List,
}

/// The scene's camera samples of each pixel of the tile `[x0, x1)` into
/// `Workspace::samples` (`n` a pixel, row by row), as the reference draws them.
fn gather_samples(job: &StripJob, ws: &mut Workspace, (x0, x1): (u32, u32), n: u32) {
    let s = &job.scene.settings;
    let dims = job.scene.sample_dims();
    ws.samples.clear();
    for y in job.y0..job.y1 {
        for x in x0..x1 {
            sampler::for_each_camera_sample(s.sampler, n, (x, y), s.seed, dims, |cs| {
                ws.samples.push(cs)
            });
        }
    }
}

/// Sample `k` of `n` of the tile `[x0, x1)` (its radiance in `scratch`) into the strip:
/// added to each pixel's sum in the order `render_pixel` sums them, or with `splats` splatted
/// at its film position through the scene's filter.
fn add_sample(
    job: &StripJob,
    ws: &Workspace,
    (x0, x1): (u32, u32),
    (k, n): (usize, usize),
    scratch: &[Color],
    out: &mut [Color],
    mut splats: Option<&mut Splats>,
) {
    let filter = job.scene.settings.filter;
    let tile_w = (x1 - x0) as usize;
    for y in job.y0..job.y1 {
        let row = ((y - job.y0) * job.width) as usize;
        let (a, b) = (row + (x0 - job.x0) as usize, row + (x1 - job.x0) as usize);
        if let Some(sp) = splats.as_deref_mut() {
            let first = (y - job.y0) as usize * tile_w;
            for (i, c) in scratch[a..b].iter().enumerate() {
                let (fx, fy) = ws.samples[(first + i) * n + k].film;
                let x = x0 + i as u32;
                sp.splat(filter, (x as f32 + fx, y as f32 + fy), *c, 1.0);
            }
        } else if k == 0 {
            out[a..b].copy_from_slice(&scratch[a..b]);
        } else {
            for (p, c) in out[a..b].iter_mut().zip(&scratch[a..b]) {
                *p += *c;
            }
        }
    }
}

/// Primary chunk `k` of `source` (sixteen camera rays, the last of a row or the list
/// padded with its last ray) and whether its rays share the eye; `None` past the last.
#[inline(always)]
fn primary_chunk<L: Lanes>(
    job: &StripJob,
    ws: &Workspace,
    source: Source,
    k: usize,
) -> Option<(Chunk<L>, bool)> {
    let (x0, x1, film) = match source {
        Source::List => {
            let rays = ws.rays.get(k * N..)?.get(..N.min(ws.rays.len() - k * N))?;
            let n = rays.len();
            if n == 0 {
                return None;
            }
            let lanes: [Ray; N] = std::array::from_fn(|lane| rays[lane.min(n - 1)]);
            let chunk = Chunk {
                o: v3_lanes(&lanes.map(|r| r.origin)),
                d: v3_lanes(&lanes.map(|r| r.dir)),
                weight: L::splat(1.0),
                through: V3::splat(Vec3::ONE),
                time: lanes.map(|r| r.time),
                pixel: std::array::from_fn(|i| (k * N + i.min(n - 1)) as u32),
                media: [0; N],
                valid: L::Mask::from_bits((1 << n) - 1),
            };
            // Rays from a still pinhole share the eye.
            let shared = !job.scene.camera.has_lens() && !job.scene.sample_dims().time;
            return Some((chunk, shared));
        }
        Source::Tile(x0, x1, film) => (x0, x1, film),
    };
    let per_row = (x1 - x0).div_ceil(N as u32) as usize;
    let y = job.y0 + (k / per_row) as u32;
    if y >= job.y1 {
        return None;
    }
    let x = x0 + ((k % per_row) * N) as u32;
    let cam = job.camera;
    let tile_w = (x1 - x0) as usize;
    let row = (y - job.y0) * job.width;
    let n = (x1 - x).min(N as u32);
    let lane_offsets: [f32; N] = std::array::from_fn(|i| i as f32);
    let i = L::splat(x as f32) + L::from_array(lane_offsets);
    let mut time = [0.0f32; N];
    let (o, d) = match film {
        Film::Jitter(sx, sy) => {
            // `Camera::ray`: u = 2(i + sx)/W − 1, v = 1 − 2(j + sy)/H.
            let v = L::splat(1.0 - 2.0 * (y as f32 + sy) * cam.inv_height);
            let u = L::splat(2.0) * (i + L::splat(sx)) * L::splat(cam.inv_width) - L::splat(1.0);
            let dir = (V3::splat(cam.forward) + V3::splat(cam.right).scale(u))
                + V3::splat(cam.up).scale(v);
            (V3::splat(cam.origin), dir.normalize())
        }
        Film::Sample { k, n: spp, lens } => {
            let first = (y - job.y0) as usize * tile_w + (x - x0) as usize;
            let sample = |lane: usize| {
                let lane = lane.min(n as usize - 1);
                ws.samples[(first + lane) * spp + k]
            };
            if lens {
                // The thin lens or a shutter: `Camera::generate` itself, lane by lane.
                let timed = job.scene.sample_dims().time;
                let rays: [Ray; N] = std::array::from_fn(|lane| {
                    let px = x + lane.min(n as usize - 1) as u32;
                    job.scene.camera.generate(px, y, &sample(lane), timed)
                });
                time = rays.map(|r| r.time);
                (
                    v3_lanes(&rays.map(|r| r.origin)),
                    v3_lanes(&rays.map(|r| r.dir)),
                )
            } else {
                // `Camera::generate`'s pinhole arithmetic with each lane's offset.
                let sx = L::from_array(std::array::from_fn(|l| sample(l).film.0));
                let sy = L::from_array(std::array::from_fn(|l| sample(l).film.1));
                let yy = L::splat(y as f32);
                let u = L::splat(2.0) * (i + sx) * L::splat(cam.inv_width) - L::splat(1.0);
                let v = L::splat(1.0) - L::splat(2.0) * (yy + sy) * L::splat(cam.inv_height);
                let dir = (V3::splat(cam.forward) + V3::splat(cam.right).scale(u))
                    + V3::splat(cam.up).scale(v);
                (V3::splat(cam.origin), dir.normalize())
            }
        }
    };
    let chunk = Chunk {
        o,
        d,
        weight: L::splat(1.0),
        through: V3::splat(Vec3::ONE),
        time,
        pixel: std::array::from_fn(|k| row + (x - job.x0) + k as u32),
        media: [0; N],
        valid: L::Mask::from_bits((1 << n) - 1),
    };
    let shared = !matches!(film, Film::Sample { lens: true, .. });
    Some((chunk, shared))
}

/// One wavefront: the camera rays of `source` made and traced sixteen at a time, then
/// each depth's batch that the previous one left, until none is left (or the wavefront's
/// rays, [`TILE_RAYS_PER_PIXEL`] a camera ray, are spent). The one place
/// [`trace_chunk`] is called from.
#[inline(always)]
fn trace_wave<L: Lanes>(
    job: &StripJob,
    ws: &mut Workspace,
    out: &mut [Color],
    source: Source,
    stats: &mut RayStats,
) {
    ws.media.clear();
    ws.media.push(MediumStack::default());
    ws.next.clear();
    let cameras = match source {
        Source::Tile(x0, x1, _) => (x1 - x0) as usize * (job.y1 - job.y0) as usize,
        Source::List => ws.rays.len(),
    };
    let mut rays_left = cameras * TILE_RAYS_PER_PIXEL;
    ws.next.limit = rays_left;
    let (mut depth, mut k) = (0, 0);
    loop {
        let next = if depth == 0 {
            primary_chunk::<L>(job, ws, source, k)
        } else {
            (k < ws.current.len().div_ceil(N)).then(|| (ws.current.chunk::<L>(k), false))
        };
        let Some((chunk, shared_apex)) = next else {
            // This depth is done: the next one traces the batch it left.
            if ws.next.len() == 0 {
                break;
            }
            rays_left = rays_left.saturating_sub(ws.next.len());
            std::mem::swap(&mut ws.current, &mut ws.next);
            ws.next.clear();
            ws.next.limit = rays_left;
            (depth, k) = (depth + 1, 0);
            continue;
        };
        if depth == 0 {
            stats.primary += chunk.valid.bits().count_ones() as u64;
        }
        trace_chunk(job, &chunk, depth, shared_apex, ws, out, stats);
        k += 1;
    }
}
