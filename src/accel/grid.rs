//! `grid`: Stage 3, the lecture's uniform grid — "a ray will travel through these cubes".
//! The scene's box is cut into equal cells, each listing the items whose (padded) box
//! overlaps it, and a ray walks the cells it pierces in order with the 3D-DDA of
//! Amanatides & Woo, "A Fast Voxel Traversal Algorithm for Ray Tracing" (Eurographics
//! 1987); resolution after Cleary & Wyvill, "Analysis of an algorithm for fast ray
//! tracing using uniform space subdivision" (1988).
//!
//! | parameter | value | meaning |
//! |---|---|---|
//! | cells | `LAMBDA · N` in all, `LAMBDA = 4` | per axis ∝ the scene's extent: `n_a = e_a · ∛(λN / V)` |
//! | flat axes | 1 cell | an axis that would get < 1 cell gets 1, and the others share `λN` |
//! | max per axis | 256 | at most 2²⁴ cells |
//! | reference budget | 16·N + 1024 | item references in all cells; where the resolution above would exceed it (items that overlap many cells, such as many coincident ones), each axis is scaled down by ∛(budget / references) until they fit: memory stays linear in N whatever the overlap |
//! | padding | 1e-5 of the scene's size plus rounding of its coordinates | item boxes grow by it before insertion, so DDA rounding at a cell border cannot skip an item |
//! | mailbox | none shared | an item is tested only in the first of its cells the ray visits (the visited cells inside an item's box form one run, because the walk is monotone on every axis), so each item is tested at most once per ray with no per-ray state beyond the previous cell |
//! | stop | first cell whose exit lies beyond the best hit | hits found beyond the current cell are kept but do not end the walk |

use super::{AccelKind, Accelerator, BlockTriangle, Closest, TraversalStats};
use crate::math::{Aabb, Ray, Vec3};

/// Cells per item, for a cubic scene.
const LAMBDA: f64 = 4.0;
const MAX_RES: u32 = 256;
/// Item references all cells' lists may hold: this many per item, plus [`BUDGET_BASE`]
/// (as the octree's budget).
const BUDGET_PER_ITEM: u64 = 16;
const BUDGET_BASE: u64 = 1024;

/// The cells an item was inserted into: the box `lo..=hi` of cell coordinates, 12 bytes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
struct CellRange {
    lo: [u16; 3],
    hi: [u16; 3],
}

const _: () = assert!(std::mem::size_of::<CellRange>() == 12);

impl CellRange {
    /// How many cells the range covers.
    fn cells(&self) -> u64 {
        (0..3)
            .map(|a| u64::from(self.hi[a] - self.lo[a]) + 1)
            .product()
    }

    #[inline]
    fn contains(&self, c: [i32; 3]) -> bool {
        (0..3).all(|a| c[a] >= self.lo[a] as i32 && c[a] <= self.hi[a] as i32)
    }
}

#[derive(Clone, Debug)]
pub struct Grid {
    /// The padded scene box; cells tile it exactly.
    bounds: Aabb,
    res: [u32; 3],
    cell_size: Vec3,
    inv_cell_size: Vec3,
    /// Items of cell `c` are `cell_items[cell_start[c]..cell_start[c + 1]]`.
    cell_start: Vec<u32>,
    cell_items: Vec<u32>,
    /// Per item, the cells it was inserted into (for the first-visit rule).
    item_cells: Vec<CellRange>,
}

impl Grid {
    pub fn build(bounds: &[Aabb]) -> Self {
        let scene = bounds.iter().fold(Aabb::EMPTY, |a, &b| a.union(b));
        if bounds.is_empty() {
            return Self {
                bounds: Aabb::EMPTY,
                res: [1; 3],
                cell_size: Vec3::ONE,
                inv_cell_size: Vec3::ONE,
                cell_start: vec![0, 0],
                cell_items: vec![],
                item_cells: vec![],
            };
        }
        let pad = padding(&scene);
        let grid_box = Aabb {
            min: scene.min - pad,
            max: scene.max + pad,
        };
        // The cells' lists hold at most the budget: where items overlap so much that the
        // resolution the count asks for would exceed it, a coarser grid (each axis
        // scaled by the cube root of budget / references, until it fits; one cell holds
        // every item once).
        let budget = BUDGET_PER_ITEM * bounds.len() as u64 + BUDGET_BASE;
        let mut res = resolution(grid_box.extent(), bounds.len());
        let mut grid = loop {
            let grid = Self::empty_cells(grid_box, res, bounds, pad);
            let refs: u64 = grid.item_cells.iter().map(CellRange::cells).sum();
            if refs <= budget || res == [1; 3] {
                break grid;
            }
            let f = (budget as f64 / refs as f64).cbrt();
            res = res.map(|r| ((r as f64 * f) as u32).max(1));
        };
        let res = grid.res;
        // Counting sort into cells: count, prefix-sum, fill.
        let cells = (res[0] * res[1] * res[2]) as usize;
        let mut start = vec![0u32; cells + 1];
        for r in &grid.item_cells {
            grid.for_each_cell(r, |c| start[c + 1] += 1);
        }
        for c in 0..cells {
            start[c + 1] += start[c];
        }
        let mut fill = start.clone();
        let mut items = vec![0u32; start[cells] as usize];
        for (item, r) in grid.item_cells.iter().enumerate() {
            grid.for_each_cell(r, |c| {
                items[fill[c] as usize] = item as u32;
                fill[c] += 1;
            });
        }
        grid.cell_start = start;
        grid.cell_items = items;
        grid
    }

    /// The grid of `res` cells over `grid_box`, with each item's cell range but no
    /// cell lists yet.
    fn empty_cells(grid_box: Aabb, res: [u32; 3], bounds: &[Aabb], pad: f32) -> Self {
        let res_v = Vec3::new(res[0] as f32, res[1] as f32, res[2] as f32);
        let cell_size = grid_box.extent() / res_v;
        let mut grid = Self {
            bounds: grid_box,
            res,
            cell_size,
            inv_cell_size: cell_size.recip(),
            cell_start: vec![],
            cell_items: vec![],
            item_cells: Vec::with_capacity(bounds.len()),
        };
        for b in bounds {
            let lo = grid.cell_of(b.min - pad);
            let hi = grid.cell_of(b.max + pad);
            grid.item_cells.push(CellRange {
                lo: lo.map(|c| c as u16),
                hi: hi.map(|c| c as u16),
            });
        }
        grid
    }

    /// Cells per axis.
    pub fn resolution(&self) -> [u32; 3] {
        self.res
    }

    /// Cell coordinates of a point, clamped into the grid.
    fn cell_of(&self, p: Vec3) -> [i32; 3] {
        let c = ((p - self.bounds.min) * self.inv_cell_size).floor();
        std::array::from_fn(|a| (c[a].max(0.0) as i32).min(self.res[a] as i32 - 1))
    }

    fn index(&self, c: [i32; 3]) -> usize {
        c[0] as usize
            + self.res[0] as usize * (c[1] as usize + self.res[1] as usize * c[2] as usize)
    }

    fn for_each_cell(&self, r: &CellRange, mut f: impl FnMut(usize)) {
        for z in r.lo[2]..=r.hi[2] {
            for y in r.lo[1]..=r.hi[1] {
                for x in r.lo[0]..=r.hi[0] {
                    f(self.index([x as i32, y as i32, z as i32]));
                }
            }
        }
    }

    #[inline]
    fn items_in(&self, cell: usize) -> &[u32] {
        &self.cell_items[self.cell_start[cell] as usize..self.cell_start[cell + 1] as usize]
    }

    /// Starts the walk of `ray` over `[0, t_max]`, or `None` if it misses the grid.
    #[inline]
    fn walk(&self, ray: &Ray, t_max: f32) -> Option<Walk> {
        if self.item_cells.is_empty() {
            return None;
        }
        let inv = ray.dir.recip();
        let (t0, _) = self.bounds.hit_interval(ray, inv, 0.0, t_max)?;
        let cell = self.cell_of(ray.at(t0));
        let step: [i32; 3] = std::array::from_fn(|a| {
            if ray.dir[a] > 0.0 {
                1
            } else if ray.dir[a] < 0.0 {
                -1
            } else {
                0
            }
        });
        let mut w = Walk {
            cell,
            prev: None,
            step,
            t_next: [f32::INFINITY; 3],
            origin: ray.origin,
            inv,
        };
        for a in 0..3 {
            w.t_next[a] = self.next_crossing(&w, a);
        }
        Some(w)
    }

    /// Parameter at which the ray leaves the walk's cell through its face on axis `a`,
    /// computed from the face's coordinate (not accumulated) so that error cannot grow.
    #[inline]
    fn next_crossing(&self, w: &Walk, a: usize) -> f32 {
        if w.step[a] == 0 {
            return f32::INFINITY;
        }
        let k = w.cell[a] + (w.step[a] > 0) as i32;
        let face = self.bounds.min[a] + k as f32 * self.cell_size[a];
        (face - w.origin[a]) * w.inv[a]
    }

    /// Moves to the next cell; false when the ray leaves the grid.
    #[inline]
    fn advance(&self, w: &mut Walk) -> bool {
        let a = if w.t_next[0] <= w.t_next[1] && w.t_next[0] <= w.t_next[2] {
            0
        } else if w.t_next[1] <= w.t_next[2] {
            1
        } else {
            2
        };
        if w.t_next[a] == f32::INFINITY {
            return false;
        }
        w.prev = Some(w.cell);
        w.cell[a] += w.step[a];
        if w.cell[a] < 0 || w.cell[a] >= self.res[a] as i32 {
            return false;
        }
        w.t_next[a] = self.next_crossing(w, a);
        true
    }

    /// Whether this is the first cell of `item` on the ray: the previous cell (if any)
    /// lies outside the item's cell box.
    #[inline]
    fn first_visit(&self, w: &Walk, item: u32) -> bool {
        w.prev
            .is_none_or(|p| !self.item_cells[item as usize].contains(p))
    }
}

impl Accelerator for Grid {
    const KIND: AccelKind = AccelKind::Grid;

    fn build_over(bounds: &[Aabb], _: &[Option<BlockTriangle>]) -> Self {
        Self::build(bounds)
    }

    fn memory_bytes(&self) -> usize {
        std::mem::size_of::<Self>()
            + self.cell_start.len() * 4
            + self.cell_items.len() * 4
            + self.item_cells.len() * std::mem::size_of::<CellRange>()
    }

    #[inline]
    fn closest<F>(
        &self,
        ray: &Ray,
        mut t_max: f32,
        stats: &mut TraversalStats,
        mut test: F,
    ) -> Closest
    where
        F: FnMut(u32, f32) -> Option<f32>,
    {
        let Some(mut w) = self.walk(ray, t_max) else {
            return Closest::of_callback(t_max);
        };
        loop {
            stats.nodes += 1;
            for &item in self.items_in(self.index(w.cell)) {
                if self.first_visit(&w, item) {
                    stats.primitive_tests += 1;
                    if let Some(t) = test(item, t_max) {
                        t_max = t;
                    }
                }
            }
            // The best hit lies inside this cell (or before it): no later cell can hold a
            // nearer one. This also ends the walk where the segment ends.
            if t_max <= w.t_exit() || !self.advance(&mut w) {
                return Closest::of_callback(t_max);
            }
        }
    }

    #[inline]
    fn any<F>(&self, ray: &Ray, t_max: f32, stats: &mut TraversalStats, mut test: F) -> bool
    where
        F: FnMut(u32, f32) -> bool,
    {
        let Some(mut w) = self.walk(ray, t_max) else {
            return false;
        };
        loop {
            stats.nodes += 1;
            for &item in self.items_in(self.index(w.cell)) {
                if self.first_visit(&w, item) {
                    stats.primitive_tests += 1;
                    if test(item, t_max) {
                        return true;
                    }
                }
            }
            if t_max <= w.t_exit() || !self.advance(&mut w) {
                return false;
            }
        }
    }
}

/// The state of one ray's walk: all on the stack, nothing shared between queries.
#[derive(Clone, Copy, Debug)]
struct Walk {
    cell: [i32; 3],
    prev: Option<[i32; 3]>,
    step: [i32; 3],
    /// Parameter of the next face crossing on each axis.
    t_next: [f32; 3],
    origin: Vec3,
    inv: Vec3,
}

impl Walk {
    #[inline]
    fn t_exit(&self) -> f32 {
        self.t_next[0].min(self.t_next[1]).min(self.t_next[2])
    }
}

/// How far item boxes (and the grid box) grow: 1e-5 of the scene's size plus a few ulps
/// of its coordinates, never zero.
pub(crate) fn padding(scene: &Aabb) -> f32 {
    let size = scene.extent().max_element();
    let magnitude = scene.min.abs().max(scene.max.abs()).max_element();
    (1e-5 * size + 8.0 * f32::EPSILON * magnitude).max(1e-12)
}

/// Cells per axis for `n` items in a box of `extent`: `λn` cells in all, shaped like the
/// box. An axis that would get less than one cell gets one and drops out, and the rest
/// share the budget again (a flat scene becomes a 2D grid).
fn resolution(extent: Vec3, n: usize) -> [u32; 3] {
    let e = extent.as_dvec3().to_array();
    let target = (LAMBDA * n as f64).max(1.0);
    let mut active = [true; 3];
    let mut cells = [1.0f64; 3];
    loop {
        let k = active.iter().filter(|&&a| a).count();
        if k == 0 {
            break;
        }
        let volume: f64 = (0..3).filter(|&a| active[a]).map(|a| e[a]).product();
        let per_unit = (target / volume).powf(1.0 / k as f64);
        let mut dropped = false;
        for a in 0..3 {
            if !active[a] {
                continue;
            }
            cells[a] = e[a] * per_unit;
            if cells[a] < 1.0 {
                cells[a] = 1.0;
                active[a] = false;
                dropped = true;
            }
        }
        if !dropped {
            break;
        }
    }
    cells.map(|c| {
        if c.is_finite() {
            (c.round() as u32).clamp(1, MAX_RES)
        } else {
            1
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn resolution_follows_count_and_aspect() {
        // 1000 items in a cube: ∛4000 = 15.87 → 16 per axis.
        assert_eq!(resolution(Vec3::ONE, 1000), [16, 16, 16]);
        // Twice as long on x: n_x = 2·∛(4000/2) = 25.2, n_y = n_z = 12.6.
        assert_eq!(resolution(Vec3::new(2.0, 1.0, 1.0), 1000), [25, 13, 13]);
        // Flat in z: a 2D grid of √4000 = 63.2 per side.
        assert_eq!(resolution(Vec3::new(1.0, 1.0, 1e-6), 1000), [63, 63, 1]);
        // One item: 4 cells in a cube, ∛4 = 1.59 → 2 per axis.
        assert_eq!(resolution(Vec3::ONE, 1), [2, 2, 2]);
        assert_eq!(resolution(Vec3::ONE, 100_000_000), [256, 256, 256]);
    }

    /// 64 unit boxes centred at (1, 3, 5, 7)³: the scene box is [0.5, 7.5]³.
    fn lattice() -> Vec<Aabb> {
        let mut v = vec![];
        for z in 0..4 {
            for y in 0..4 {
                for x in 0..4 {
                    let c = Vec3::new(x as f32, y as f32, z as f32) * 2.0 + Vec3::ONE;
                    v.push(Aabb::new(c - Vec3::splat(0.5), c + Vec3::splat(0.5)));
                }
            }
        }
        v
    }

    #[test]
    fn axis_ray_walks_one_row_and_stops_in_the_hit_cell() {
        let g = Grid::build(&lattice());
        // 64 items in a cube: ∛256 = 6.35 → 6 per axis.
        assert_eq!(g.resolution(), [6, 6, 6]);
        // Along x through the row y = z = 1 (item centres x = 1, 3, 5, 7).
        let ray = Ray::new(Vec3::new(-1.0, 1.0, 1.0), Vec3::X);
        let mut stats = TraversalStats::default();
        let t = g.any(&ray, f32::INFINITY, &mut stats, |_, _| false);
        assert!(!t);
        // All 6 cells of the row, each of the row's 4 items once.
        assert_eq!(stats.nodes, 6);
        assert_eq!(stats.primitive_tests, 4);
        // Closest: item 0 (box x ∈ [0.5, 1.5]) is hit at t = 1.5, inside the first cell
        // (x ∈ [0.5, 1.67]): the walk stops there.
        let mut stats = TraversalStats::default();
        let t = g
            .closest(&ray, f32::INFINITY, &mut stats, |i, t_max| {
                let t = 1.5 + 2.0 * (i % 4) as f32;
                (t < t_max).then_some(t)
            })
            .t;
        assert_eq!((t, stats.nodes, stats.primitive_tests), (1.5, 1, 1));
        // Item 0 missed, item 1 (x ∈ [2.5, 3.5], cells 1 and 2) hit on its far side at
        // t = 4.5 (x = 3.5): found in cell 1, which ends at t = 3.83, so the walk goes on
        // into cell 2 (ending at t = 5) and stops there without testing item 1 again.
        let mut stats = TraversalStats::default();
        let mut tested = vec![];
        let t = g
            .closest(&ray, f32::INFINITY, &mut stats, |i, t_max| {
                tested.push(i);
                (i == 1 && 4.5 < t_max).then_some(4.5)
            })
            .t;
        assert_eq!(t, 4.5);
        assert_eq!(tested, vec![0, 1]);
        assert_eq!(stats.nodes, 3);
    }

    #[test]
    fn every_item_is_tested_at_most_once() {
        let g = Grid::build(&lattice());
        let dirs = [
            Vec3::new(1.0, 0.7, 0.3),
            Vec3::new(-0.2, 1.0, 0.9),
            Vec3::new(0.0, 0.0, 1.0),
            Vec3::new(1.0, 1.0, 1.0),
            Vec3::new(-1.0, -1.0, 0.0),
        ];
        for d in dirs {
            for o in [
                Vec3::splat(-1.0),
                Vec3::new(4.0, 4.0, 4.0),
                Vec3::new(8.5, 8.5, 0.0),
            ] {
                let ray = Ray::new(o, d.normalize());
                let mut seen = vec![0u32; 64];
                let mut stats = TraversalStats::default();
                g.any(&ray, f32::INFINITY, &mut stats, |i, _| {
                    seen[i as usize] += 1;
                    false
                });
                assert!(seen.iter().all(|&n| n <= 1), "{o} {d}: {seen:?}");
                assert_eq!(stats.primitive_tests, seen.iter().sum::<u32>() as u64);
            }
        }
        // A big item across the whole grid is tested once, not once per cell.
        let mut boxes = lattice();
        boxes.push(Aabb::new(Vec3::ZERO, Vec3::splat(8.0)));
        let g = Grid::build(&boxes);
        let ray = Ray::new(
            Vec3::new(-1.0, 0.3, 0.2),
            Vec3::new(1.0, 0.9, 0.8).normalize(),
        );
        let mut big = 0;
        g.any(
            &ray,
            f32::INFINITY,
            &mut TraversalStats::default(),
            |i, _| {
                big += (i == 64) as u32;
                false
            },
        );
        assert_eq!(big, 1);
    }

    #[test]
    fn misses_empty_and_short_segments() {
        let g = Grid::build(&lattice());
        let away = Ray::new(Vec3::splat(-1.0), -Vec3::X);
        let mut stats = TraversalStats::default();
        assert!(!g.any(&away, f32::INFINITY, &mut stats, |_, _| true));
        assert_eq!(stats, TraversalStats::default());
        // Ends before the grid.
        let short = Ray::new(Vec3::new(-1.0, 1.0, 1.0), Vec3::X);
        assert!(!g.any(&short, 0.5, &mut stats, |_, _| true));
        let empty = Grid::build(&[]);
        assert!(!empty.any(&short, f32::INFINITY, &mut stats, |_, _| true));
        assert_eq!(
            empty.closest(&short, 7.0, &mut stats, |_, _| Some(1.0)).t,
            7.0
        );
    }
}
