//! Surfaces that no occluder can shadow: per light and surface triangle (or cell of one),
//! whether nothing can stand between any of its points and the light, found at load by
//! separating-axis tests.

use super::Occluders;
use super::occluders::MAX_LIGHT_POINTS;
use super::separating_axis::{HullAxes, hull_may_meet};
use crate::bvh::Bvh;
use crate::geometry::Bounds3;
use glam::{DVec3, Vec3};

/// Most separating-axis tests [`unblocked_surfaces`] runs per light (a few microseconds each);
/// past them the remaining surfaces are left to the per-point classification.
pub const UNBLOCKED_TEST_BUDGET: usize = 20_000;

/// Cells per side of a triangle's barycentric grid in [`Unblocked::Cells`].
pub const CELLS: usize = 16;

/// 64-bit words of a cell mask.
const CELL_WORDS: usize = CELLS * CELLS / 64;

/// One bit per cell of a triangle's barycentric grid.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub struct CellMask(pub [u64; CELL_WORDS]);

impl CellMask {
    /// Sets cell `k`.
    pub fn set(&mut self, k: usize) {
        self.0[k / 64] |= 1 << (k % 64);
    }
    /// Whether cell `k` is set.
    #[inline]
    pub fn get(&self, k: usize) -> bool {
        self.0[k / 64] >> (k % 64) & 1 == 1
    }
    /// Number of cells set.
    pub fn count(&self) -> u32 {
        self.0.iter().map(|w| w.count_ones()).sum()
    }
    /// Whether no cell is set.
    pub fn is_empty(&self) -> bool {
        self.0.iter().all(|w| *w == 0)
    }
    /// The mask of cell `k` alone.
    pub fn single(k: usize) -> CellMask {
        let mut m = CellMask::default();
        m.set(k);
        m
    }
}

/// Which points of a surface triangle see a light unblocked whatever their position
/// ([`unblocked_surfaces`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Unblocked {
    /// Not known for any point: classify each.
    No,
    /// Every point.
    Whole,
    /// The points of the cells whose bit is set: cell `CELLS * i + j` holds the barycentrics
    /// `b1` in `[i, i + 1] / CELLS` and `b2` in `[j, j + 1] / CELLS`.
    Cells(CellMask),
}

impl Unblocked {
    /// Whether the point at barycentrics `(b1, b2)` (none: only a whole-triangle answer) is
    /// known unblocked.
    #[inline]
    pub fn at(self, bary: Option<(f32, f32)>) -> bool {
        match (self, bary) {
            (Unblocked::Whole, _) => true,
            (Unblocked::Cells(bits), Some((b1, b2))) => {
                let cell = |b: f32| ((b * CELLS as f32) as usize).min(CELLS - 1);
                bits.get(CELLS * cell(b1) + cell(b2))
            }
            _ => false,
        }
    }
}

/// Most surfaces [`unblocked_surfaces`] analyses per light: the largest ones, which hold the
/// most shading points (a tessellated mesh's small triangles would spend the budget on few).
pub const UNBLOCKED_MAX_SURFACES: usize = 4096;

/// Occluder sets up to this size are scanned in index order; larger ones are queried through
/// their BVH for the boxes that meet a region's.
const LINEAR_OCCLUDERS: usize = 4096;

/// Per surface triangle of a scene, [`Unblocked`] for one light: one bit per triangle for
/// [`Unblocked::Whole`], and the few triangles with cells, so that a million-triangle scene
/// costs an eighth of a byte per triangle and light.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct UnblockedMap {
    whole: Vec<u64>,
    /// Ascending by triangle.
    cells: Vec<(u32, CellMask)>,
}

impl UnblockedMap {
    /// What is known for surface triangle `prim`.
    pub fn get(&self, prim: u32) -> Unblocked {
        let i = prim as usize;
        if self
            .whole
            .get(i / 64)
            .is_some_and(|w| w >> (i % 64) & 1 == 1)
        {
            return Unblocked::Whole;
        }
        match self.cells.binary_search_by_key(&prim, |c| c.0) {
            Ok(k) => Unblocked::Cells(self.cells[k].1),
            Err(_) => Unblocked::No,
        }
    }

    /// Whether the point of `prim` at barycentrics `bary` (none: only a whole-triangle
    /// answer) is known unblocked.
    #[inline]
    pub fn at(&self, prim: u32, bary: Option<(f32, f32)>) -> bool {
        let i = prim as usize;
        if self
            .whole
            .get(i / 64)
            .is_some_and(|w| w >> (i % 64) & 1 == 1)
        {
            return true;
        }
        !self.cells.is_empty() && self.get(prim).at(bary)
    }

    /// Bytes held on the heap.
    pub fn heap_bytes(&self) -> usize {
        self.whole.capacity() * 8 + self.cells.capacity() * std::mem::size_of::<(u32, CellMask)>()
    }

    /// The triangles with an answer other than [`Unblocked::No`], ascending.
    pub fn iter(&self) -> impl Iterator<Item = (u32, Unblocked)> + '_ {
        let mut whole = (0..self.whole.len() * 64)
            .filter(|&i| self.whole[i / 64] >> (i % 64) & 1 == 1)
            .map(|i| (i as u32, Unblocked::Whole))
            .peekable();
        let mut cells = self
            .cells
            .iter()
            .map(|(i, m)| (*i, Unblocked::Cells(*m)))
            .peekable();
        std::iter::from_fn(move || match (whole.peek(), cells.peek()) {
            (Some(a), Some(b)) if a.0 < b.0 => whole.next(),
            (Some(_), Some(_)) | (None, Some(_)) => cells.next(),
            (Some(_), None) => whole.next(),
            (None, None) => None,
        })
    }

    fn set(&mut self, prim: usize, u: Unblocked) {
        match u {
            Unblocked::No => {}
            Unblocked::Whole => {
                if self.whole.len() <= prim / 64 {
                    self.whole.resize(prim / 64 + 1, 0);
                }
                self.whole[prim / 64] |= 1 << (prim % 64);
            }
            Unblocked::Cells(m) => {
                let k = self.cells.partition_point(|c| (c.0 as usize) < prim);
                self.cells.insert(k, (prim as u32, m));
            }
        }
    }
}

/// For each surface (the first `nsurf` triangles of `scene`): where no occluder of `occ` (other
/// than the surface itself) meets the convex hull of the surface, or of one cell of it, and the
/// light's triangles. A segment from a point of that region to a point of the light lies in
/// the hull, so then nothing can block it: every shading point there is fully lit by the light
/// (where above its horizon). `light` is the light's points: a point light's position, or an
/// area light's vertices. A triangle that is not unblocked whole, and is much larger than the
/// light and than an eighth of the scene, is tried cell by cell ([`Unblocked::Cells`]; a cell's four corners may lie
/// outside the triangle, which only widens its hull). Occluders whose box misses the hull's
/// box are passed over; the rest take [`hull_may_meet`], with a gap of `1e-6`
/// of the coordinates' size required (f32 shading points lie within ~1e-7 of it of their
/// triangle). The cost is bounded by geometry counts, not time (so results are deterministic):
/// at most [`UNBLOCKED_MAX_SURFACES`] surfaces (beyond that many, the largest of those at
/// least 1/64 of the scene's size), and [`UNBLOCKED_TEST_BUDGET`] separating-axis tests.
pub fn unblocked_surfaces(
    scene: &Bvh,
    nsurf: usize,
    light: &[Vec3],
    occ: &Occluders,
) -> UnblockedMap {
    let mut out = UnblockedMap::default();
    // The distinct points, in order.
    let mut seen = std::collections::HashSet::new();
    let mut light_pts: Vec<DVec3> = light
        .iter()
        .filter(|v| seen.insert(v.to_array().map(f32::to_bits)))
        .map(|v| v.as_dvec3())
        .collect();
    // A light of many vertices by its box's corners (a convex superset of it), as the occluder
    // sets take it: each hull test is a pass over the points.
    if light_pts.len() > MAX_LIGHT_POINTS {
        light_pts = Bounds3::of_points(light.iter().copied())
            .corners_f64()
            .to_vec();
        // A flat box's corners coincide in pairs.
        let mut kept: Vec<DVec3> = Vec::with_capacity(8);
        for p in light_pts {
            if !kept.contains(&p) {
                kept.push(p);
            }
        }
        light_pts = kept;
    }
    if light_pts.is_empty() || nsurf == 0 {
        return out;
    }
    let size = |pts: &mut dyn Iterator<Item = DVec3>| {
        let (lo, hi) = pts.fold(
            (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY)),
            |(lo, hi), p| (lo.min(p), hi.max(p)),
        );
        (hi - lo).length()
    };
    let tri = |s: usize| scene.triangle(s as u32).v.map(|v| v.as_dvec3());
    let light_size = size(&mut light_pts.iter().copied());
    let (slo, shi) = scene.bounds().as_dvec3();
    let scene_size = (shi - slo).length();
    let pad = 2e-6
        * scene.bounds().magnitude().max(
            light_pts
                .iter()
                .fold(0.0f64, |m, p| m.max(p.abs().max_element())) as f32,
        );
    let linear = occ.len() <= LINEAR_OCCLUDERS;
    let mut budget = UNBLOCKED_TEST_BUDGET;
    let mut near: Vec<u32> = Vec::new();
    // Whether no occluder but `s` meets the hull of `region` and the light; false once the
    // budget is spent.
    let mut free = |s: usize, region: &[DVec3]| {
        let mut pts = light_pts.clone();
        pts.extend_from_slice(region);
        let (lo, hi) = pts.iter().fold(
            (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY)),
            |(lo, hi), p| (lo.min(*p), hi.max(*p)),
        );
        near.clear();
        if linear {
            near.extend(occ.prims(scene));
        } else {
            // Only subtrees whose boxes may meet the hull (its face planes and the axes).
            let axes = HullAxes::new(&pts, pad as f64);
            let b = Bounds3::new(lo.as_vec3() - pad, hi.as_vec3() + pad);
            // Once more candidates than the budget holds are found, the answer is "not
            // known": stop opening nodes.
            let (found, cap) = (std::cell::Cell::new(0usize), budget + 1);
            occ.query(
                scene,
                |nb| {
                    let (l, h) = nb.as_dvec3();
                    found.get() <= cap && nb.overlaps(&b) && axes.may_meet_box(l, h)
                },
                |_, t| {
                    let (l, h) = t.bounds().as_dvec3();
                    let keep = found.get() <= cap && axes.may_meet_box(l, h);
                    found.set(found.get() + keep as usize);
                    keep
                },
                &mut near,
            );
            if near.len() > budget + 1 {
                // More tests than the budget holds (one may be `s` itself).
                budget = 0;
                return false;
            }
        }
        for &o in &near {
            if o as usize == s {
                continue;
            }
            let t = tri(o as usize);
            let (tlo, thi) = (t[0].min(t[1]).min(t[2]), t[0].max(t[1]).max(t[2]));
            let mag = lo
                .abs()
                .max(hi.abs())
                .max(tlo.abs())
                .max(thi.abs())
                .max_element();
            let tol = 1e-6 * mag;
            if (tlo - hi).max_element() > tol || (lo - thi).max_element() > tol {
                continue;
            }
            if budget == 0 {
                return false;
            }
            budget -= 1;
            if hull_may_meet(&pts, &t, tol) {
                return false;
            }
        }
        true
    };
    // The surfaces analysed: all, or the largest (by area; ties by index), in index order.
    let chosen: Vec<usize> = if nsurf <= UNBLOCKED_MAX_SURFACES {
        (0..nsurf).collect()
    } else {
        let area = |s: usize| {
            let v = tri(s);
            (v[1] - v[0]).cross(v[2] - v[0]).length() as f32
        };
        let mut by_size: Vec<(f32, u32)> = (0..nsurf).map(|s| (area(s), s as u32)).collect();
        by_size.select_nth_unstable_by(UNBLOCKED_MAX_SURFACES - 1, |a, b| {
            b.0.total_cmp(&a.0).then(a.1.cmp(&b.1))
        });
        // And of those only triangles of at least 1/64 of the scene's size: smaller ones hold
        // few shading points (a tessellated mesh's triangles), so testing them costs more
        // than it saves.
        let min_size = scene_size / 64.0;
        let mut c: Vec<usize> = by_size[..UNBLOCKED_MAX_SURFACES]
            .iter()
            .map(|x| x.1 as usize)
            .filter(|&s| size(&mut tri(s).into_iter()) >= min_size)
            .collect();
        c.sort_unstable();
        c
    };
    let mut whole = vec![false; chosen.len()];
    for (k, &s) in chosen.iter().enumerate() {
        whole[k] = free(s, &tri(s));
    }
    // Then the cells of large triangles, largest first (they hold the most shading points).
    let mut large: Vec<(usize, f64)> = chosen
        .iter()
        .zip(&whole)
        .filter(|(_, w)| !**w)
        .map(|(&s, _)| (s, size(&mut tri(s).into_iter())))
        .filter(|(_, size)| *size > 4.0 * light_size && *size > scene_size / 8.0)
        .collect();
    large.sort_by(|a, b| b.1.total_cmp(&a.1));
    for (&s, _) in chosen.iter().zip(&whole).filter(|(_, w)| **w) {
        out.set(s, Unblocked::Whole);
    }
    for (s, _) in large {
        let v = tri(s);
        let at = |b1: f64, b2: f64| v[0] + (v[1] - v[0]) * b1 + (v[2] - v[0]) * b2;
        let mut bits = CellMask::default();
        for i in 0..CELLS {
            for j in 0..CELLS - i {
                let (a1, a2) = (i as f64 / CELLS as f64, j as f64 / CELLS as f64);
                let (c1, c2) = (a1 + 1.0 / CELLS as f64, a2 + 1.0 / CELLS as f64);
                let corners = [at(a1, a2), at(c1, a2), at(c1, c2), at(a1, c2)];
                if free(s, &corners) {
                    bits.set(CELLS * i + j);
                }
            }
        }
        if !bits.is_empty() {
            out.set(s, Unblocked::Cells(bits));
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::Triangle;
    use crate::prepared::PreparedScene;
    use crate::sampling::{Rng, square_to_triangle};
    use crate::scene::{LightMode, seed_scene};
    use crate::test_support::segment_hits;

    fn bary_point(t: &Triangle, [b0, b1, b2]: [f32; 3]) -> DVec3 {
        t.v[0].as_dvec3() * b0 as f64
            + t.v[1].as_dvec3() * b1 as f64
            + t.v[2].as_dvec3() * b2 as f64
    }

    /// Brute force: no segment from a random point of `s` that `u` calls unblocked to a point
    /// `target` draws crosses any triangle of `all` other than `s` and those in `skip` (the
    /// light's own). Returns how many segments were checked.
    fn never_blocked(
        all: &[Triangle],
        s: usize,
        u: Unblocked,
        skip: &[usize],
        r: &mut Rng,
        target: &dyn Fn(&mut Rng) -> DVec3,
    ) -> usize {
        let mut checked = 0;
        for _ in 0..600 {
            let b = square_to_triangle(r.uniform(), r.uniform());
            if !u.at(Some((b[1], b[2]))) {
                continue;
            }
            let a = bary_point(&all[s], b);
            let y = target(r);
            // Stop just short of both ends: triangles sharing the surface's edges touch it.
            let (a2, y2) = (a + (y - a) * 1e-6, y - (y - a) * 1e-6);
            for (i, o) in all.iter().enumerate() {
                let o = o.v.map(|v| v.as_dvec3());
                assert!(
                    i == s || skip.contains(&i) || !segment_hits(a2, y2, &o),
                    "surface {s} ({u:?}) at {a} is blocked by triangle {i}"
                );
            }
            checked += 1;
        }
        checked
    }

    /// A random point of a random one of the `light` triangles of `all`.
    fn on_light<'a>(all: &'a [Triangle], light: &'a [usize]) -> impl Fn(&mut Rng) -> DVec3 + 'a {
        move |r| {
            let li = light[(r.uniform() * light.len() as f32) as usize % light.len()];
            bary_point(&all[li], square_to_triangle(r.uniform(), r.uniform()))
        }
    }

    /// The seed's walls see the whole light from everywhere (the hexahedron's shadow never
    /// reaches them), its floor only from some cells; every point flagged unblocked survives
    /// brute force.
    #[test]
    fn seed_walls_are_unblocked_and_brute_force_agrees() {
        let scene = seed_scene();
        let accel = PreparedScene::new(&scene, LightMode::Area);
        let mut r = Rng::new(5);
        let nsurf = scene.triangles.len();
        let all: Vec<Triangle> = (0..accel.prims.len() as u32)
            .map(|i| *accel.bvh.triangle(i))
            .collect();
        let light: Vec<usize> = (nsurf..all.len()).collect();
        let mut floor_cells = 0;
        for (i, t) in scene.triangles.iter().enumerate() {
            let name = &scene.materials[t.material as usize].name;
            let u = accel.area_unblocked[0].get(i as u32);
            match name.as_str() {
                "walls" => assert_eq!(u, Unblocked::Whole, "wall triangle {i}"),
                "floor" => {
                    let Unblocked::Cells(bits) = u else {
                        panic!("floor triangle {i}: {u:?}");
                    };
                    floor_cells += bits.count();
                }
                _ => {}
            }
            if u != Unblocked::No {
                assert!(
                    never_blocked(&all, i, u, &light, &mut r, &on_light(&all, &light)) > 0,
                    "triangle {i}"
                );
            }
        }
        assert!(floor_cells > 0);
    }

    /// A big scene (the bunny subdivided, ~16 k triangles: more surfaces than are analysed
    /// and more occluders than are scanned in order): the room's walls are still found
    /// unblocked whole and the floor in cells, and brute force agrees.
    #[test]
    fn big_scenes_analyse_their_largest_surfaces_and_brute_force_agrees() {
        let mut scene = crate::scene::procedural::bunny_scene();
        let m = &mut scene.meshes[0];
        m.mesh = crate::scene::procedural::subdivide(&m.mesh, 1);
        m.materials = vec![m.materials[0]; m.mesh.indices.len()];
        let accel = PreparedScene::new(&scene, LightMode::Area);
        let n = scene.surface_count();
        assert!(n > UNBLOCKED_MAX_SURFACES && accel.area_occluders[0].len() > LINEAR_OCCLUDERS);
        let all: Vec<Triangle> = (0..accel.prims.len() as u32)
            .map(|i| *accel.bvh.triangle(i))
            .collect();
        let light: Vec<usize> = (n..all.len()).collect();
        let mut r = Rng::new(8);
        let (mut walls, mut floor_cells) = (0, 0);
        for (i, t) in scene.triangles.iter().enumerate() {
            let u = accel.area_unblocked[0].get(i as u32);
            match scene.materials[t.material as usize].name.as_str() {
                "walls" => walls += (u == Unblocked::Whole) as usize,
                "floor" => {
                    if let Unblocked::Cells(b) = u {
                        floor_cells += b.count()
                    }
                }
                _ => {}
            }
            if u != Unblocked::No {
                assert!(never_blocked(&all, i, u, &light, &mut r, &on_light(&all, &light)) > 0);
            }
        }
        assert_eq!(walls, 8);
        assert!(floor_cells > 0);
        // Whatever of the bunny was flagged survives brute force too.
        for (s, u) in accel.area_unblocked[0]
            .iter()
            .filter(|(s, _)| *s as usize >= scene.triangles.len())
            .take(20)
        {
            never_blocked(&all, s as usize, u, &light, &mut r, &on_light(&all, &light));
        }
    }

    #[test]
    fn the_map_lists_what_it_holds_in_order() {
        let mut m = UnblockedMap::default();
        m.set(130, Unblocked::Whole);
        m.set(5, Unblocked::Cells(CellMask::single(3)));
        m.set(7, Unblocked::Whole);
        m.set(200, Unblocked::Cells(CellMask::single(1)));
        m.set(9, Unblocked::No);
        let got: Vec<(u32, Unblocked)> = m.iter().collect();
        assert_eq!(
            got,
            vec![
                (5, Unblocked::Cells(CellMask::single(3))),
                (7, Unblocked::Whole),
                (130, Unblocked::Whole),
                (200, Unblocked::Cells(CellMask::single(1))),
            ]
        );
        assert_eq!(m.get(9), Unblocked::No);
        assert_eq!(m.get(100_000), Unblocked::No);
        assert!(m.at(7, None) && !m.at(5, None) && !m.at(9, Some((0.1, 0.1))));
    }

    /// The same for the seed's point light: its shadow rays are skipped only where brute-force
    /// segments to the light never meet a triangle; most of the room is such.
    #[test]
    fn seed_point_light_unblocked_points_survive_brute_force() {
        let scene = seed_scene();
        let accel = PreparedScene::new(&scene, LightMode::Point);
        let mut r = Rng::new(6);
        let all: Vec<Triangle> = (0..accel.prims.len() as u32)
            .map(|i| *accel.bvh.triangle(i))
            .collect();
        let p = accel.lights.points[0].p.as_dvec3();
        let mut flagged = 0;
        for (s, u) in accel.point_unblocked[0].iter() {
            flagged += 1;
            never_blocked(&all, s as usize, u, &[], &mut r, &|_| p);
        }
        // The walls, ceiling and floor (in cells) at least.
        assert!(flagged >= 10, "{flagged}");
    }

    /// Random scenes: a light, small occluders and surfaces, and a large floor and wall (cut
    /// into cells) in a box; every point flagged unblocked survives brute force, and whole,
    /// cell and no answers all occur.
    #[test]
    fn unblocked_surfaces_survive_brute_force_on_random_scenes() {
        let mut r = Rng::new(11);
        let (mut whole, mut cells, mut no, mut checked) = (0, 0, 0, 0);
        for _ in 0..100 {
            let u = |r: &mut Rng| Vec3::new(r.uniform(), r.uniform(), r.uniform());
            let mut tris = vec![
                Triangle::new(
                    Vec3::ZERO,
                    Vec3::new(0.0, 0.0, 4.0),
                    Vec3::new(4.0, 0.0, 4.0),
                ),
                Triangle::new(
                    Vec3::ZERO,
                    Vec3::new(4.0, 0.0, 0.0),
                    Vec3::new(4.0, 3.0, 0.0),
                ),
            ];
            for _ in 0..12 {
                let c = u(&mut r) * Vec3::new(4.0, 2.5, 4.0);
                let t = Triangle::new(c, c + u(&mut r) - 0.5, c + u(&mut r) - 0.5);
                if t.n.length() > 0.9 {
                    tris.push(t);
                }
            }
            let nsurf = tris.len();
            let c = Vec3::new(1.0 + 2.0 * r.uniform(), 2.9, 1.0 + 2.0 * r.uniform());
            let light = [
                Triangle::new(
                    c,
                    c + Vec3::new(0.5, 0.0, 0.0),
                    c + Vec3::new(0.0, 0.0, 0.5),
                ),
                Triangle::new(
                    c + Vec3::new(0.5, 0.0, 0.0),
                    c + Vec3::new(0.5, 0.0, 0.5),
                    c + Vec3::new(0.0, 0.0, 0.5),
                ),
            ];
            tris.extend(light.iter().copied());
            let scene_box = crate::geometry::Bounds3::new(Vec3::splat(-1.0), Vec3::splat(5.0));
            let pts: Vec<Vec3> = light.iter().flat_map(|t| t.v).collect();
            let bvh = Bvh::new(tris.clone());
            let occ = Occluders::new(&bvh, &scene_box, &pts, nsurf..nsurf + 2);
            let flags = unblocked_surfaces(&bvh, nsurf, &pts, &occ);
            let lights: Vec<usize> = (nsurf..nsurf + 2).collect();
            for s in 0..nsurf {
                let f = flags.get(s as u32);
                match f {
                    Unblocked::Whole => whole += 1,
                    Unblocked::Cells(_) => cells += 1,
                    Unblocked::No => no += 1,
                }
                if f != Unblocked::No {
                    checked +=
                        never_blocked(&tris, s, f, &lights, &mut r, &on_light(&tris, &lights));
                }
            }
        }
        assert!(
            whole > 50 && cells > 20 && no > 50,
            "{whole} / {cells} / {no}"
        );
        assert!(checked > 50_000, "{checked}");
    }

    /// A cell lookup finds the cell whose barycentric square holds the point.
    #[test]
    fn cell_lookup_matches_the_grid() {
        for i in 0..CELLS {
            for j in 0..CELLS - i {
                let u = Unblocked::Cells(CellMask::single(CELLS * i + j));
                let c = |k: usize| (k as f32 + 0.5) / CELLS as f32;
                assert!(u.at(Some((c(i), c(j)))));
                assert!(!u.at(Some((c(j), c(i)))) || i == j);
                assert!(!u.at(None));
            }
        }
        assert!(Unblocked::Whole.at(None) && !Unblocked::No.at(Some((0.1, 0.1))));
    }
}
