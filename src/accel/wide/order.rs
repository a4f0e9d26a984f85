//! The order in which a batch query traces incoherent rays, and tracing in it while the
//! answers land in the caller's order: [`Scratch`].
//!
//! Rays that arrive in no order, such as shadow rays from points spread at random over a
//! mesh, start far apart one after another: each walks its own part of the tree, finds
//! little of it in the cache left by the ray before, and no two neighbours make a packet.
//! Sorted by the octant of their direction and then along a Morton curve through their
//! origins (as Garanzha and Loop sort rays, "Fast Ray Sorting and Breadth-First Packet
//! Traversal for GPU Ray Tracing", 2010), rays from nearby points towards the same light
//! become neighbours: they share the nodes they visit, and runs of them pass the packet
//! test. Measured on the EPYC (Zen 1), `whitted bench rays`, 2 threads, 1M rays sorted
//! offline and traced as packets, closest / any hit in Mrays/s:
//!
//! | rays | file order | sorted |
//! |---|---|---|
//! | bunny_sub2 shadow | 3.84 / 6.70 | 9.15 / 14.26 |
//! | bunny_sub4 shadow | 2.14 / 4.14 | 5.33 / 9.65 |
//!
//! Random rays (random origins and directions) gain less: sorted, they share the cache
//! near their origins but go different ways (bunny_sub4: 1.10x / 1.18x one ray after
//! another, sorted offline). That is less than the sort itself costs (about 35 ms a batch
//! of 1M rays here, with the gather and the answers' return), so [`sorting_pays`] keeps
//! them in their order.
//!
//! The sort is a parallel least-significant-digit radix sort of the 30-bit keys, three
//! passes of 10 bits. It is stable, so the order depends on the rays alone, not on the
//! threads.

use super::rays::{CHUNK, Hit, TriangleRay};
use crate::math::{Aabb, Vec3};
use crate::simd::prefetch;
use rayon::prelude::*;
use std::sync::atomic::{AtomicU64, Ordering::Relaxed};

/// Bits of the Morton code per axis of the origin.
const AXIS_BITS: u32 = 9;
/// Bits of the key: the direction's octant above the origin's Morton code.
const KEY_BITS: u32 = 3 + 3 * AXIS_BITS;
/// Bits the radix sort takes per pass.
const DIGIT_BITS: u32 = 10;
const _: () = assert!(KEY_BITS.is_multiple_of(DIGIT_BITS) && KEY_BITS <= 32);
/// Rays ahead whose memory the gather of a sorted chunk asks for.
const AHEAD: usize = 16;
/// Rays a thread sorts at a time in one pass of the radix sort.
const PART: usize = 1 << 16;

/// The working memory of a sorted batch, 16 bytes a ray: the rays' keys and indices,
/// sorted, and room for their answers (the sort's second buffer before). A tree keeps it
/// from one batch to the next: fresh memory costs a page fault every 4 KB, which on the
/// EPYC's VM was about 12 ms a batch of 1M rays.
#[derive(Debug, Default)]
pub(super) struct Scratch {
    /// Per ray, its key above its index; in sorted order once [`Scratch::sort`] ran.
    items: Vec<AtomicU64>,
    spare: Vec<AtomicU64>,
}

impl Scratch {
    /// Sorts `rays` by [`key`] in a grid of 512³ cells over `bounds` (origins outside it
    /// count as in its nearest cell), keeping the order of rays with the same key.
    ///
    /// Precondition: fewer than 2³² rays.
    pub fn sort(&mut self, rays: &[TriangleRay], bounds: Aabb) {
        assert!(u32::try_from(rays.len()).is_ok(), "at most 2^32 - 1 rays");
        for v in [&mut self.items, &mut self.spare] {
            v.truncate(rays.len());
            v.resize_with(rays.len(), || AtomicU64::new(0));
        }
        let (min, scale) = grid(bounds);
        self.items
            .par_iter()
            .zip(rays)
            .enumerate()
            .for_each(|(i, (item, r))| {
                item.store(u64::from(key(r, min, scale)) << 32 | i as u64, Relaxed)
            });
        for pass in 0..KEY_BITS / DIGIT_BITS {
            radix_pass(&self.items, &self.spare, 32 + pass * DIGIT_BITS);
            std::mem::swap(&mut self.items, &mut self.spare);
        }
    }

    /// The rays' indices in sorted order.
    pub fn order(&self) -> Vec<u32> {
        self.items
            .par_iter()
            .map(|k| k.load(Relaxed) as u32)
            .collect()
    }

    /// Traces `rays` in the sorted order, [`CHUNK`] rays at a time over rayon's pool,
    /// `trace` answering each chunk, and puts ray `i`'s answer in `out[i]`.
    ///
    /// Precondition: [`Scratch::sort`] sorted these `rays`, and `out` is as long.
    pub fn trace<T: Answer>(
        &mut self,
        rays: &[TriangleRay],
        out: &mut [T],
        trace: impl Fn(&[TriangleRay], &mut [T]) + Sync,
    ) {
        assert!(rays.len() == out.len() && self.items.len() == out.len());
        // Each ray's answer goes to its own slot, so no two threads write one slot and
        // the relaxed stores need no order (rayon's join orders them before the copy).
        let answers = &self.spare;
        self.items.par_chunks(CHUNK).for_each_init(
            || (Vec::with_capacity(CHUNK), Vec::with_capacity(CHUNK)),
            |(chunk, found), items| {
                chunk.clear();
                let index = |i: &AtomicU64| i.load(Relaxed) as u32 as usize;
                // The rays are scattered over the batch: ask for them a few ahead
                // (bunny_sub1 / sub2 shadow rays 1.00-1.07x).
                for i in items.iter().take(AHEAD) {
                    prefetch(rays.as_ptr().wrapping_add(index(i)).cast());
                }
                for (k, i) in items.iter().enumerate() {
                    if let Some(a) = items.get(k + AHEAD) {
                        prefetch(rays.as_ptr().wrapping_add(index(a)).cast());
                    }
                    chunk.push(rays[index(i)]);
                }
                found.clear();
                found.resize(items.len(), T::unpack(0));
                trace(chunk, found);
                for (i, a) in items.iter().zip(found.iter()) {
                    answers[index(i)].store(a.pack(), Relaxed);
                }
            },
        );
        out.par_iter_mut()
            .zip(answers.par_iter())
            .for_each(|(o, a)| *o = T::unpack(a.load(Relaxed)));
    }
}

/// Rays [`sorting_pays`] looks at.
const SAMPLE: usize = 1024;
/// `1 − cos` of the angle between two directions below which [`sorting_pays`] counts
/// them as going the same way (about 8°).
const SAME_WAY: f32 = 0.01;

/// Whether sorting `rays` (by [`key`] in the grid over `bounds`) would make neighbours
/// go the same way, so that they share their walks and form packets: true when most of
/// [`SAMPLE`] rays spread over the batch, sorted, go the same way as the one before
/// them in the same octant. Sorting pays for shadow rays towards a light, and costs
/// more than it gains for random rays (bunny_sub2, 1M rays: 0.72x; bunny_sub4: 0.87x,
/// closest hits). In the 1024 sorted rays of the benchmark files, the mean `1 − cos`
/// between neighbours is 0.0006 for shadow rays and 0.25 for random rays.
pub(super) fn sorting_pays(rays: &[TriangleRay], bounds: Aabb) -> bool {
    let (min, scale) = grid(bounds);
    let step = (rays.len() / SAMPLE).max(1);
    let mut sample: Vec<(u32, Vec3)> = rays
        .iter()
        .step_by(step)
        .map(|r| (key(r, min, scale), r.dir.normalize_or_zero()))
        .collect();
    sample.sort_unstable_by_key(|s| s.0);
    let octant = |k: u32| k >> (3 * AXIS_BITS);
    let (mut same, mut pairs) = (0, 0);
    for w in sample.windows(2) {
        if octant(w[0].0) == octant(w[1].0) {
            pairs += 1;
            same += (1.0 - w[0].1.dot(w[1].1) < SAME_WAY) as usize;
        }
    }
    2 * same > pairs
}

/// The corner and the cells a unit of the sort's grid over `bounds`.
fn grid(bounds: Aabb) -> (Vec3, Vec3) {
    if bounds.is_empty() {
        return (Vec3::ZERO, Vec3::ONE);
    }
    let cells = (1u32 << AXIS_BITS) as f32;
    (
        bounds.min,
        Vec3::splat(cells) / bounds.extent().max(Vec3::splat(f32::MIN_POSITIVE)),
    )
}

/// The sort key of `r`: its direction's octant (three sign bits) above the Morton code
/// of its origin in the grid that starts at `min` with `scale` cells a unit.
fn key(r: &TriangleRay, min: Vec3, scale: Vec3) -> u32 {
    let d = r.dir;
    let octant = (d.x.is_sign_negative() as u32) << 2
        | (d.y.is_sign_negative() as u32) << 1
        | d.z.is_sign_negative() as u32;
    let last = ((1u32 << AXIS_BITS) - 1) as f32;
    // `as u32` takes NaN to 0, and the clamp keeps infinities in the grid.
    let cell = |o: f32, m: f32, s: f32| ((o - m) * s).clamp(0.0, last) as u32;
    let o = r.origin;
    let morton = spread(cell(o.x, min.x, scale.x)) << 2
        | spread(cell(o.y, min.y, scale.y)) << 1
        | spread(cell(o.z, min.z, scale.z));
    octant << (3 * AXIS_BITS) | morton
}

/// The low 10 bits of `x` moved to every third bit (bit `i` to bit `3i`).
fn spread(x: u32) -> u32 {
    let mut x = x & 0x3ff;
    x = (x | x << 16) & 0x0300_00ff;
    x = (x | x << 8) & 0x0300_f00f;
    x = (x | x << 4) & 0x030c_30c3;
    (x | x << 2) & 0x0924_9249
}

/// One stable pass of the radix sort: `from`'s items into `to` by their digit at
/// `shift`. Each part of [`PART`] items counts its digits, then writes its items to the
/// slots that the counts of all parts give it: the slots of different parts never meet,
/// so the relaxed atomic stores are plain stores that need no order between threads
/// (rayon's join orders them before the next pass).
fn radix_pass(from: &[AtomicU64], to: &[AtomicU64], shift: u32) {
    const DIGITS: usize = 1 << DIGIT_BITS;
    let digit = |v: u64| ((v >> shift) as usize) & (DIGITS - 1);
    let counts: Vec<Box<[u32; DIGITS]>> = from
        .par_chunks(PART)
        .map(|part| {
            let mut c = Box::new([0u32; DIGITS]);
            for v in part {
                c[digit(v.load(Relaxed))] += 1;
            }
            c
        })
        .collect();
    // Part p's first slot for digit d: every item of a smaller digit, then those of
    // digit d in the parts before p.
    let mut starts = counts.clone();
    let mut next = 0u32;
    for d in 0..DIGITS {
        for (s, c) in starts.iter_mut().zip(&counts) {
            s[d] = next;
            next += c[d];
        }
    }
    from.par_chunks(PART)
        .zip(starts)
        .for_each(|(part, mut slot)| {
            for v in part {
                let v = v.load(Relaxed);
                let d = digit(v);
                to[slot[d] as usize].store(v, Relaxed);
                slot[d] += 1;
            }
        });
}

/// A query's answer for one ray, packed in 64 bits while the threads write the answers
/// of a sorted batch in the caller's order.
pub(super) trait Answer: Copy + Send + Sync {
    fn pack(self) -> u64;
    fn unpack(bits: u64) -> Self;
}

impl Answer for Hit {
    fn pack(self) -> u64 {
        u64::from(self.t.to_bits()) | u64::from(self.prim) << 32
    }
    fn unpack(bits: u64) -> Self {
        Hit {
            t: f32::from_bits(bits as u32),
            prim: (bits >> 32) as u32,
        }
    }
}

impl Answer for bool {
    fn pack(self) -> u64 {
        self as u64
    }
    fn unpack(bits: u64) -> Self {
        bits != 0
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::Rng;

    fn ray(o: [f32; 3], d: [f32; 3]) -> TriangleRay {
        TriangleRay {
            origin: Vec3::from(o),
            dir: Vec3::from(d),
            t_min: 0.0,
            t_max: f32::INFINITY,
        }
    }

    #[test]
    fn spread_moves_each_bit_to_every_third() {
        assert_eq!(spread(0b1), 0b1);
        assert_eq!(spread(0b11), 0b1001);
        assert_eq!(spread(0b101), 0b1_000_001);
        assert_eq!(spread(0x3ff), 0x0924_9249);
        for i in 0..10 {
            assert_eq!(spread(1 << i), 1 << (3 * i));
        }
    }

    #[test]
    fn the_order_is_a_stable_sort_by_key() {
        let mut rng = Rng::new(7);
        // More rays than a part, so that the passes merge several parts' counts; a few
        // non-finite origins and directions among them.
        let mut rays: Vec<TriangleRay> = (0..3 * PART + 123)
            .map(|_| {
                ray(
                    [
                        rng.next_f32() * 4.0 - 2.0,
                        rng.next_f32(),
                        rng.next_f32() * 9.0,
                    ],
                    [
                        rng.next_f32() - 0.5,
                        rng.next_f32() - 0.5,
                        rng.next_f32() - 0.5,
                    ],
                )
            })
            .collect();
        rays[5].origin.x = f32::NAN;
        rays[77].origin.y = f32::INFINITY;
        rays[1000].dir = Vec3::splat(f32::NAN);
        let bounds = Aabb::new(Vec3::new(-2.0, 0.0, 0.0), Vec3::new(1.0, 1.0, 8.0));
        let mut scratch = Scratch::default();
        scratch.sort(&rays, bounds);
        let order = scratch.order();
        let (min, scale) = grid(bounds);
        let mut expect: Vec<u32> = (0..rays.len() as u32).collect();
        expect.sort_by_key(|&i| key(&rays[i as usize], min, scale));
        assert_eq!(order, expect);
    }

    #[test]
    fn sorting_pays_for_rays_towards_a_light_not_for_random_rays() {
        let mut rng = Rng::new(3);
        let bounds = Aabb::new(Vec3::ZERO, Vec3::ONE);
        let light = Vec3::new(0.3, 4.0, 0.6);
        let (mut towards, mut random) = (Vec::new(), Vec::new());
        for _ in 0..20_000 {
            let o = Vec3::new(rng.next_f32(), rng.next_f32(), rng.next_f32());
            let d = Vec3::new(rng.next_f32(), rng.next_f32(), rng.next_f32()) - 0.5;
            towards.push(ray(o.into(), (light - o).normalize().into()));
            random.push(ray(o.into(), d.normalize().into()));
        }
        assert!(sorting_pays(&towards, bounds));
        assert!(!sorting_pays(&random, bounds));
        // Half and half, interleaved: most sorted neighbours differ.
        let mixed: Vec<TriangleRay> = towards
            .iter()
            .zip(&random)
            .flat_map(|(a, b)| [*a, *b])
            .collect();
        assert!(!sorting_pays(&mixed, bounds));
    }

    #[test]
    fn octants_come_first_then_nearby_origins() {
        // Two clusters of origins far apart, each with rays of two octants, interleaved.
        let rays: Vec<TriangleRay> = (0..64)
            .map(|i| {
                let far = (i % 2) as f32 * 10.0;
                let dz = if i % 4 < 2 { 1.0 } else { -1.0 };
                ray([far + i as f32 * 1e-3, 0.0, 0.0], [0.0, 0.0, dz])
            })
            .collect();
        let mut scratch = Scratch::default();
        scratch.sort(&rays, Aabb::new(Vec3::ZERO, Vec3::new(10.0, 1.0, 1.0)));
        let order = scratch.order();
        let side = |i: u32| {
            (
                rays[i as usize].dir.z < 0.0,
                rays[i as usize].origin.x > 5.0,
            )
        };
        // Four runs of 16: each octant's near cluster, then its far one.
        let runs: Vec<_> = order.chunks(16).map(|c| side(c[0])).collect();
        assert_eq!(
            runs,
            [(false, false), (false, true), (true, false), (true, true)]
        );
        for c in order.chunks(16) {
            assert!(c.iter().all(|&i| side(i) == side(c[0])));
        }
    }

    #[test]
    fn answers_land_in_the_callers_order() {
        let mut scratch = Scratch::default();
        // A second, smaller batch reuses the first one's memory.
        for n in [2 * CHUNK + 5, CHUNK - 3] {
            // Origins from right to left: sorted, the chunks hold rays from the other end.
            let rays: Vec<TriangleRay> = (0..n)
                .map(|i| ray([(n - i) as f32, 0.0, 0.0], [1.0, 0.0, 0.0]))
                .collect();
            scratch.sort(&rays, Aabb::new(Vec3::ZERO, Vec3::new(n as f32, 1.0, 1.0)));
            let order = scratch.order();
            assert!(order[0] as usize > n - 10 && (order[n - 1] as usize) < 10);
            let mut out = vec![Hit::MISS; n];
            scratch.trace(&rays, &mut out, |chunk, found| {
                for (r, f) in chunk.iter().zip(found) {
                    *f = Hit {
                        t: r.origin.x * 0.5,
                        prim: n as u32 - r.origin.x as u32,
                    };
                }
            });
            for (i, h) in out.iter().enumerate() {
                assert_eq!((h.t, h.prim), ((n - i) as f32 * 0.5, i as u32));
            }
            let mut any = vec![false; n];
            scratch.trace(&rays, &mut any, |chunk, found| {
                for (r, f) in chunk.iter().zip(found) {
                    *f = (r.origin.x as u32).is_multiple_of(3);
                }
            });
            assert!(
                any.iter()
                    .enumerate()
                    .all(|(i, &a)| a == (n - i).is_multiple_of(3))
            );
        }
    }
}
