//! A bounding-volume hierarchy over world-space triangles, in f64.
//!
//! Why our own and not the `bvh` crate: that crate pulls in nalgebra and
//! works in f32; the truth needs f64 end to end (a scene 1e6 from the origin
//! must trace as precisely as one at it) and a hit filter (back faces of
//! single-sided materials and alpha-masked texels let the ray through, as
//! the rasterizer culls and discards them). A median split on the longest
//! axis of the centroid bounds is enough: the truth is judged by its
//! correctness, which the tests check against brute force, and a scene of a
//! few thousand triangles traces at millions of rays per second either way.
//!
//! Memory: one 56-byte node per leaf of at most [`LEAF`] triangles (under
//! 2·T/LEAF + 1 nodes) plus one index per triangle.

use glam::DVec3;

/// Triangles per leaf at most.
const LEAF: usize = 4;

/// A triangle's corners, world space.
pub type Tri = [DVec3; 3];

/// A ray hit: the triangle's index, the distance and the barycentrics of
/// corners 1 and 2.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Hit {
    pub tri: usize,
    pub t: f64,
    pub u: f64,
    pub v: f64,
}

#[derive(Clone, Copy, Debug)]
struct Node {
    min: DVec3,
    max: DVec3,
    /// Leaf: first index into `order`; inner: index of the left child (the right is left + 1).
    start: u32,
    /// Leaf: triangle count (> 0); inner: 0.
    count: u32,
}

#[derive(Clone, Debug)]
pub struct Bvh {
    nodes: Vec<Node>,
    order: Vec<u32>,
}

/// Möller–Trumbore, two-sided; `None` for a miss, a parallel ray, or a hit
/// outside (t_min, t_max).
pub fn intersect(tri: &Tri, origin: DVec3, dir: DVec3, t_min: f64, t_max: f64) -> Option<(f64, f64, f64)> {
    let e1 = tri[1] - tri[0];
    let e2 = tri[2] - tri[0];
    let p = dir.cross(e2);
    let det = e1.dot(p);
    if det.abs() < 1e-300 {
        return None;
    }
    let inv = 1.0 / det;
    let s = origin - tri[0];
    let u = s.dot(p) * inv;
    if !(0.0..=1.0).contains(&u) {
        return None;
    }
    let q = s.cross(e1);
    let v = dir.dot(q) * inv;
    if v < 0.0 || u + v > 1.0 {
        return None;
    }
    let t = e2.dot(q) * inv;
    (t > t_min && t < t_max).then_some((t, u, v))
}

fn bounds_of(tris: &[Tri], idx: &[u32]) -> (DVec3, DVec3) {
    idx.iter().fold((DVec3::INFINITY, DVec3::NEG_INFINITY), |(lo, hi), &i| {
        let t = &tris[i as usize];
        (lo.min(t[0]).min(t[1]).min(t[2]), hi.max(t[0]).max(t[1]).max(t[2]))
    })
}

/// Entry distance of a ray into a box, if it enters before `t_max`.
fn slab(min: DVec3, max: DVec3, origin: DVec3, inv_dir: DVec3, t_max: f64) -> Option<f64> {
    let a = (min - origin) * inv_dir;
    let b = (max - origin) * inv_dir;
    // NaN (0 · ∞ on a face) is dropped by min/max, which keep the number.
    let near = a.min(b).max_element().max(0.0);
    let far = a.max(b).min_element().min(t_max);
    (near <= far).then_some(near)
}

impl Bvh {
    pub fn build(tris: &[Tri]) -> Bvh {
        let mut bvh = Bvh { nodes: Vec::with_capacity(2 * tris.len() / LEAF + 1), order: (0..tris.len() as u32).collect() };
        let (min, max) = bounds_of(tris, &bvh.order);
        bvh.nodes.push(Node { min, max, start: 0, count: tris.len() as u32 });
        let mut stack = vec![0usize];
        while let Some(n) = stack.pop() {
            let Node { start, count, .. } = bvh.nodes[n];
            if (count as usize) <= LEAF {
                continue;
            }
            let range = start as usize..(start + count) as usize;
            let centroid = |i: u32| (tris[i as usize][0] + tris[i as usize][1] + tris[i as usize][2]) / 3.0;
            let (clo, chi) = bvh.order[range.clone()].iter().fold((DVec3::INFINITY, DVec3::NEG_INFINITY), |(lo, hi), &i| {
                let c = centroid(i);
                (lo.min(c), hi.max(c))
            });
            let ext = chi - clo;
            let axis = if ext.x >= ext.y && ext.x >= ext.z {
                0
            } else if ext.y >= ext.z {
                1
            } else {
                2
            };
            let mid = count as usize / 2;
            bvh.order[range.clone()].select_nth_unstable_by(mid, |&a, &b| centroid(a)[axis].total_cmp(&centroid(b)[axis]));
            let left = bvh.nodes.len();
            for (s, c) in [(start, mid as u32), (start + mid as u32, count - mid as u32)] {
                let (min, max) = bounds_of(tris, &bvh.order[s as usize..(s + c) as usize]);
                bvh.nodes.push(Node { min, max, start: s, count: c });
            }
            bvh.nodes[n] = Node { start: left as u32, count: 0, ..bvh.nodes[n] };
            stack.extend([left, left + 1]);
        }
        bvh
    }

    /// The nearest hit in (t_min, t_max) that `accept` lets stop the ray
    /// (it sees each candidate and may let the ray pass through it).
    pub fn closest(&self, tris: &[Tri], origin: DVec3, dir: DVec3, t_min: f64, t_max: f64, accept: impl Fn(&Hit) -> bool) -> Option<Hit> {
        if tris.is_empty() {
            return None;
        }
        let inv_dir = DVec3::ONE / dir;
        let mut best: Option<Hit> = None;
        let mut limit = t_max;
        // A fixed stack (no allocation per ray): a median split is balanced, so its depth is about
        // log2(T / LEAF) + 1, and 64 levels would take 2^60 triangles.
        let mut stack = [0u32; 64];
        let mut len = 1;
        while len > 0 {
            len -= 1;
            let node = self.nodes[stack[len] as usize];
            if slab(node.min, node.max, origin, inv_dir, limit).is_none() {
                continue;
            }
            if node.count == 0 {
                let (l, r) = (node.start, node.start + 1);
                let dl = slab(self.nodes[l as usize].min, self.nodes[l as usize].max, origin, inv_dir, limit);
                let dr = slab(self.nodes[r as usize].min, self.nodes[r as usize].max, origin, inv_dir, limit);
                // Nearer child popped first.
                let push: &[u32] = match (dl, dr) {
                    (Some(a), Some(b)) if a < b => &[r, l],
                    (Some(_), Some(_)) => &[l, r],
                    (Some(_), None) => &[l],
                    (None, Some(_)) => &[r],
                    (None, None) => &[],
                };
                stack[len..len + push.len()].copy_from_slice(push);
                len += push.len();
                continue;
            }
            for &i in &self.order[node.start as usize..(node.start + node.count) as usize] {
                if let Some((t, u, v)) = intersect(&tris[i as usize], origin, dir, t_min, limit) {
                    let hit = Hit { tri: i as usize, t, u, v };
                    if accept(&hit) {
                        limit = t;
                        best = Some(hit);
                    }
                }
            }
        }
        best
    }
}

/// The nearest accepted hit by testing every triangle: the BVH's reference.
pub fn brute_force(tris: &[Tri], origin: DVec3, dir: DVec3, t_min: f64, t_max: f64, accept: impl Fn(&Hit) -> bool) -> Option<Hit> {
    let mut best: Option<Hit> = None;
    for (i, tri) in tris.iter().enumerate() {
        if let Some((t, u, v)) = intersect(tri, origin, dir, t_min, best.map_or(t_max, |b| b.t)) {
            let hit = Hit { tri: i, t, u, v };
            if accept(&hit) {
                best = Some(hit);
            }
        }
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::truth::rng::Rng;

    fn random_tris(rng: &mut Rng, n: usize) -> Vec<Tri> {
        let mut p = || DVec3::new(rng.next_f64(), rng.next_f64(), rng.next_f64()) * 10.0 - 5.0;
        (0..n)
            .map(|_| {
                let c = p();
                let q = p() * 0.1;
                let r = p() * 0.1;
                [c, c + q, c + r]
            })
            .collect()
    }

    #[test]
    fn bvh_matches_brute_force_on_random_triangles() {
        let mut rng = Rng::new(7, 0);
        let tris = random_tris(&mut rng, 1500);
        let bvh = Bvh::build(&tris);
        let (mut hits, mut filtered) = (0, 0);
        for k in 0..2000 {
            let o = DVec3::new(rng.next_f64(), rng.next_f64(), rng.next_f64()) * 12.0 - 6.0;
            let d = (DVec3::new(rng.next_f64(), rng.next_f64(), rng.next_f64()) - 0.5).normalize();
            // Every third ray lets odd triangles through, like a back-face or alpha filter.
            let accept = |h: &Hit| k % 3 != 0 || h.tri % 2 == 0;
            let a = bvh.closest(&tris, o, d, 1e-9, f64::INFINITY, accept);
            let b = brute_force(&tris, o, d, 1e-9, f64::INFINITY, accept);
            assert_eq!(a.map(|h| h.tri), b.map(|h| h.tri), "ray {k}");
            if let (Some(a), Some(b)) = (a, b) {
                assert_eq!(a.t, b.t);
                hits += 1;
                filtered += (k % 3 == 0) as u32;
            }
        }
        // Enough hits, some through the filter, to mean something.
        assert!(hits > 300 && filtered > 60, "{hits} hits, {filtered} filtered");
    }

    #[test]
    fn a_broken_tree_is_caught_by_the_comparison() {
        // Negative control: a BVH whose leaves lost a triangle must disagree
        // with brute force somewhere, so the comparison above can fail.
        let mut rng = Rng::new(8, 0);
        let tris = random_tris(&mut rng, 2000);
        let mut bvh = Bvh::build(&tris);
        let leaf = bvh.nodes.iter().position(|n| n.count > 1).expect("a leaf");
        bvh.nodes[leaf].count -= 1;
        let lost = bvh.order[(bvh.nodes[leaf].start + bvh.nodes[leaf].count) as usize] as usize;
        let t = &tris[lost];
        let target = (t[0] + t[1] + t[2]) / 3.0;
        let disagree = (0..64).any(|_| {
            let o = target + (DVec3::new(rng.next_f64(), rng.next_f64(), rng.next_f64()) - 0.5).normalize() * 0.05;
            let d = (target - o).normalize();
            let a = bvh.closest(&tris, o, d, 1e-9, f64::INFINITY, |_| true);
            let b = brute_force(&tris, o, d, 1e-9, f64::INFINITY, |_| true);
            a.map(|h| h.tri) != b.map(|h| h.tri)
        });
        assert!(disagree, "a tree missing triangle {lost} still agreed with brute force");
    }

    #[test]
    fn triangle_hit_distance_and_barycentrics() {
        let tri = [DVec3::ZERO, DVec3::X, DVec3::Y];
        let (t, u, v) = intersect(&tri, DVec3::new(0.25, 0.5, 2.0), DVec3::NEG_Z, 0.0, 10.0).expect("hit");
        assert_eq!((t, u, v), (2.0, 0.25, 0.5));
        assert!(intersect(&tri, DVec3::new(0.75, 0.5, 2.0), DVec3::NEG_Z, 0.0, 10.0).is_none());
        assert!(intersect(&tri, DVec3::new(0.25, 0.5, 2.0), DVec3::NEG_Z, 0.0, 1.5).is_none());
    }
}
