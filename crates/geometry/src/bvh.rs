//! A bounding volume hierarchy over the bounded primitives: binned surface-area
//! heuristic build (Wald 2007; pbrt-v4 §7.3), subtrees built in parallel, nodes
//! flattened depth-first so the first child follows its parent, and front-to-back
//! traversal with a fixed stack.

use crate::shape::{Prim, PrimHit};
use glam::{Vec2, Vec3, Vec3A};
use voltrace_core::{Bounds3, Ray};

/// SAH bins per axis.
const BINS: usize = 12;
/// Leaves hold at most this many primitives.
const MAX_LEAF: usize = 4;
/// Traversal stack depth (the build keeps the tree shallower than this).
const STACK: usize = 64;
/// Deepest tree the build makes: below it, ranges become leaves whatever their size.
const MAX_DEPTH: usize = STACK - 4;

/// One node: its box, and either its children (`count == 0`: the second child at
/// `offset`, the first right after this node) or a leaf's primitive range.
#[derive(Clone, Copy, Debug)]
struct Node {
    min: Vec3,
    offset: u32,
    max: Vec3,
    count: u32,
}

/// The hierarchy: primitives reordered so each leaf's are contiguous.
#[derive(Clone, Debug, Default)]
pub struct Bvh {
    nodes: Vec<Node>,
    prims: Vec<Prim>,
}

/// A primitive's box and centroid, during the build.
#[derive(Clone, Copy)]
struct Item {
    bounds: Bounds3,
    centroid: Vec3,
    index: u32,
}

/// A subtree, built (possibly on another thread) before flattening.
enum Tree {
    Leaf(Bounds3, Vec<u32>),
    Inner(Bounds3, Box<Tree>, Box<Tree>),
}

fn union(items: &[Item]) -> (Bounds3, Bounds3) {
    let mut b = Bounds3::new(Vec3::INFINITY, Vec3::NEG_INFINITY);
    let mut c = b;
    for it in items {
        b = b.union(&it.bounds);
        c.min = c.min.min(it.centroid);
        c.max = c.max.max(it.centroid);
    }
    (b, c)
}

fn area(b: &Bounds3) -> f32 {
    let e = (b.max - b.min).max(Vec3::ZERO);
    2.0 * (e.x * e.y + e.y * e.z + e.z * e.x)
}

fn build(items: &mut [Item], depth: usize) -> Tree {
    let (bounds, centroids) = union(items);
    let leaf = |items: &[Item]| Tree::Leaf(bounds, items.iter().map(|i| i.index).collect());
    if items.len() <= MAX_LEAF || depth >= MAX_DEPTH {
        return leaf(items);
    }
    let extent = centroids.max - centroids.min;
    let axis = if extent.x >= extent.y && extent.x >= extent.z {
        0
    } else if extent.y >= extent.z {
        1
    } else {
        2
    };
    if extent[axis] <= 0.0 {
        // All centroids coincide: split in the middle of the list.
        let mid = items.len() / 2;
        let (a, b) = items.split_at_mut(mid);
        return inner(bounds, a, b, depth);
    }
    // Bin the centroids and sweep for the cheapest split (SAH, unit costs).
    let lo = centroids.min[axis];
    let scale = BINS as f32 / extent[axis];
    let bin_of = |c: Vec3| (((c[axis] - lo) * scale) as usize).min(BINS - 1);
    let empty = Bounds3::new(Vec3::INFINITY, Vec3::NEG_INFINITY);
    let mut bins = [(empty, 0usize); BINS];
    for it in items.iter() {
        let b = &mut bins[bin_of(it.centroid)];
        b.0 = b.0.union(&it.bounds);
        b.1 += 1;
    }
    let mut right_area = [0.0f32; BINS];
    let (mut acc, mut n) = (empty, 0usize);
    for i in (1..BINS).rev() {
        acc = acc.union(&bins[i].0);
        n += bins[i].1;
        right_area[i] = area(&acc) * n as f32;
    }
    let (mut best, mut best_cost) = (0, f32::INFINITY);
    let (mut acc, mut n) = (empty, 0usize);
    for i in 0..BINS - 1 {
        acc = acc.union(&bins[i].0);
        n += bins[i].1;
        let cost = area(&acc) * n as f32 + right_area[i + 1];
        if n > 0 && n < items.len() && cost < best_cost {
            best = i;
            best_cost = cost;
        }
    }
    let leaf_cost = area(&bounds) * items.len() as f32;
    if best_cost.is_infinite() || (items.len() <= 16 && best_cost >= leaf_cost) {
        if items.len() <= 16 {
            return leaf(items);
        }
        let mid = items.len() / 2;
        items.select_nth_unstable_by(mid, |a, b| a.centroid[axis].total_cmp(&b.centroid[axis]));
        let (a, b) = items.split_at_mut(mid);
        return inner(bounds, a, b, depth);
    }
    let mut mid = 0;
    for i in 0..items.len() {
        if bin_of(items[i].centroid) <= best {
            items.swap(i, mid);
            mid += 1;
        }
    }
    let (a, b) = items.split_at_mut(mid);
    inner(bounds, a, b, depth)
}

fn inner(bounds: Bounds3, a: &mut [Item], b: &mut [Item], depth: usize) -> Tree {
    let (l, r) = if a.len() + b.len() > 4096 {
        rayon::join(|| build(a, depth + 1), || build(b, depth + 1))
    } else {
        (build(a, depth + 1), build(b, depth + 1))
    };
    Tree::Inner(bounds, Box::new(l), Box::new(r))
}

impl Bvh {
    /// Builds the hierarchy over `prims`.
    pub fn new(prims: Vec<Prim>) -> Self {
        if prims.is_empty() {
            return Self::default();
        }
        let mut items: Vec<Item> = prims
            .iter()
            .enumerate()
            .map(|(i, p)| {
                let bounds = p.kind.bounds();
                Item {
                    bounds,
                    centroid: bounds.center(),
                    index: i as u32,
                }
            })
            .collect();
        let tree = build(&mut items, 0);
        let mut bvh = Bvh {
            nodes: Vec::with_capacity(2 * prims.len() / MAX_LEAF + 1),
            prims: Vec::with_capacity(prims.len()),
        };
        bvh.flatten(&tree, &prims);
        bvh
    }

    fn flatten(&mut self, tree: &Tree, prims: &[Prim]) {
        match tree {
            Tree::Leaf(b, idx) => {
                self.nodes.push(Node {
                    min: b.min,
                    max: b.max,
                    offset: self.prims.len() as u32,
                    count: idx.len() as u32,
                });
                self.prims.extend(idx.iter().map(|&i| prims[i as usize]));
            }
            Tree::Inner(b, l, r) => {
                let at = self.nodes.len();
                self.nodes.push(Node {
                    min: b.min,
                    max: b.max,
                    offset: 0,
                    count: 0,
                });
                self.flatten(l, prims);
                self.nodes[at].offset = self.nodes.len() as u32;
                self.flatten(r, prims);
            }
        }
    }

    /// Number of primitives.
    pub fn len(&self) -> usize {
        self.prims.len()
    }

    /// Whether it holds no primitive.
    pub fn is_empty(&self) -> bool {
        self.prims.is_empty()
    }

    /// The box around everything.
    pub fn bounds(&self) -> Option<Bounds3> {
        self.nodes.first().map(|n| Bounds3::new(n.min, n.max))
    }

    /// The nearest hit in `(t_min, t_max)` and the primitive's surface; with `any`, the
    /// first hit found (for shadow rays).
    pub fn intersect(
        &self,
        ray: &Ray,
        t_min: f32,
        mut t_max: f32,
        normals: &[Vec3],
        uvs: &[Vec2],
        any: bool,
    ) -> Option<(PrimHit, u32)> {
        if self.nodes.is_empty() {
            return None;
        }
        // The slab test in SIMD lanes (Vec3A: min/max are single instructions, where
        // Vec3's per-lane f32::min spends three on NaN).
        let (o, inv) = (Vec3A::from(ray.o), Vec3A::from(ray.d.recip()));
        let slab = |n: &Node, t_max: f32| -> Option<f32> {
            let t0 = (Vec3A::from(n.min) - o) * inv;
            let t1 = (Vec3A::from(n.max) - o) * inv;
            let near = t0.min(t1).max_element().max(t_min);
            let far = t0.max(t1).min_element().min(t_max);
            (near <= far).then_some(near)
        };
        let mut stack = [0u32; STACK];
        let mut top = 0usize;
        let mut node = 0usize;
        let mut best = None;
        loop {
            let n = &self.nodes[node];
            if n.count > 0 {
                let first = n.offset as usize;
                for (i, p) in self.prims[first..first + n.count as usize]
                    .iter()
                    .enumerate()
                {
                    if let Some((t, b)) = p.kind.hit(ray, t_min, t_max) {
                        t_max = t;
                        best = Some((first + i, t, b));
                        if any {
                            break;
                        }
                    }
                }
                if any && best.is_some() {
                    break;
                }
            } else {
                let (a, b) = (node + 1, n.offset as usize);
                let ta = slab(&self.nodes[a], t_max);
                let tb = slab(&self.nodes[b], t_max);
                match (ta, tb) {
                    (Some(x), Some(y)) => {
                        let (near, far) = if x <= y { (a, b) } else { (b, a) };
                        stack[top] = far as u32;
                        top += 1;
                        node = near;
                        continue;
                    }
                    (Some(_), None) => {
                        node = a;
                        continue;
                    }
                    (None, Some(_)) => {
                        node = b;
                        continue;
                    }
                    (None, None) => {}
                }
            }
            if top == 0 {
                break;
            }
            top -= 1;
            node = stack[top] as usize;
        }
        // The normals and coordinates of the nearest hit alone.
        best.map(|(i, t, b)| {
            let p = &self.prims[i];
            (p.kind.surface_at(ray, t, b, normals, uvs), p.surface)
        })
    }

    /// Calls `visit(t, prim)` for every hit in `(t_min, t_max)`, in no particular
    /// order: one traversal for all the crossings of a ray (a closed mesh's inside
    /// along it).
    pub fn for_each_hit(
        &self,
        ray: &Ray,
        t_min: f32,
        t_max: f32,
        mut visit: impl FnMut(f32, &Prim),
    ) {
        if self.nodes.is_empty() {
            return;
        }
        let (o, inv) = (Vec3A::from(ray.o), Vec3A::from(ray.d.recip()));
        let slab = |n: &Node| -> bool {
            let t0 = (Vec3A::from(n.min) - o) * inv;
            let t1 = (Vec3A::from(n.max) - o) * inv;
            t0.min(t1).max_element().max(t_min) <= t0.max(t1).min_element().min(t_max)
        };
        let mut stack = [0u32; STACK];
        let mut top = 0usize;
        let mut node = 0usize;
        if !slab(&self.nodes[0]) {
            return;
        }
        loop {
            let n = &self.nodes[node];
            if n.count > 0 {
                let first = n.offset as usize;
                for p in &self.prims[first..first + n.count as usize] {
                    if let Some((t, _)) = p.kind.hit(ray, t_min, t_max) {
                        visit(t, p);
                    }
                }
            } else {
                let (a, b) = (node + 1, n.offset as usize);
                match (slab(&self.nodes[a]), slab(&self.nodes[b])) {
                    (true, true) => {
                        stack[top] = b as u32;
                        top += 1;
                        node = a;
                        continue;
                    }
                    (true, false) => {
                        node = a;
                        continue;
                    }
                    (false, true) => {
                        node = b;
                        continue;
                    }
                    (false, false) => {}
                }
            }
            if top == 0 {
                break;
            }
            top -= 1;
            node = stack[top] as usize;
        }
    }

    /// Whether the root box is hit at all (cheap early out).
    pub fn hits_bounds(&self, ray: &Ray, t_min: f32, t_max: f32) -> bool {
        self.bounds()
            .and_then(|b| b.intersect(ray, t_min, t_max))
            .is_some()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::shape::PrimKind;
    use rayon::prelude::*;

    fn random_spheres(n: usize) -> Vec<Prim> {
        let mut s = 12345u64;
        let mut r = || {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (s >> 40) as f32 / (1u64 << 24) as f32
        };
        (0..n)
            .map(|i| Prim {
                kind: PrimKind::Sphere {
                    center: Vec3::new(r(), r(), r()) * 10.0,
                    radius: 0.05 + 0.3 * r(),
                },
                surface: i as u32,
            })
            .collect()
    }

    #[test]
    fn bvh_agrees_with_brute_force() {
        let prims = random_spheres(600);
        let bvh = Bvh::new(prims.clone());
        assert_eq!(bvh.len(), 600);
        let misses: usize = (0..2000)
            .into_par_iter()
            .map(|k| {
                let a = k as f32 * 0.37;
                let o = Vec3::new(-2.0, 5.0 + 4.0 * a.sin(), 5.0 + 4.0 * (1.3 * a).cos());
                let d = Vec3::new(1.0, 0.2 * (0.7 * a).sin(), 0.2 * (1.1 * a).cos()).normalize();
                let ray = Ray::new(o, d);
                let brute = prims
                    .iter()
                    .filter_map(|p| {
                        p.kind
                            .intersect(&ray, 0.0, f32::INFINITY, &[], &[])
                            .map(|h| (h.t, p.surface))
                    })
                    .min_by(|a, b| a.0.total_cmp(&b.0));
                let fast = bvh
                    .intersect(&ray, 0.0, f32::INFINITY, &[], &[], false)
                    .map(|(h, s)| (h.t, s));
                assert_eq!(brute.is_some(), fast.is_some(), "ray {k}");
                if let (Some(a), Some(b)) = (brute, fast) {
                    assert!(
                        (a.0 - b.0).abs() < 1e-4 && a.1 == b.1,
                        "ray {k}: {a:?} vs {b:?}"
                    );
                }
                usize::from(brute.is_none())
            })
            .sum();
        assert!(
            misses > 100 && misses < 1900,
            "rays should both hit and miss: {misses}"
        );
    }

    #[test]
    fn for_each_hit_visits_every_hit_in_the_range() {
        let prims = random_spheres(400);
        let bvh = Bvh::new(prims.clone());
        let mut hits = 0;
        for k in 0..200 {
            let f = k as f32;
            let ray = Ray::new(
                Vec3::new(-1.0, 0.5 * (k % 20) as f32, (k / 20) as f32),
                Vec3::new(1.0, 0.05 * (f % 3.0) - 0.05, 0.02).normalize(),
            );
            let (t_min, t_max) = (0.5 + 0.01 * f, 9.0);
            let mut got = Vec::new();
            bvh.for_each_hit(&ray, t_min, t_max, |t, p| got.push((t, p.surface)));
            got.sort_by(|a, b| a.0.total_cmp(&b.0));
            // Brute force: each sphere's nearest hit in the range (a sphere crossed twice
            // in it has its entry found here, both by the BVH: compare entries alone).
            let mut want: Vec<(f32, u32)> = prims
                .iter()
                .filter_map(|p| p.kind.hit(&ray, t_min, t_max).map(|(t, _)| (t, p.surface)))
                .collect();
            want.sort_by(|a, b| a.0.total_cmp(&b.0));
            assert_eq!(got, want, "ray {k}");
            hits += got.len();
        }
        assert!(hits > 50, "{hits} hits: the rays must meet spheres");
    }

    #[test]
    fn any_hit_finds_an_occluder() {
        let bvh = Bvh::new(random_spheres(500));
        let ray = Ray::new(Vec3::new(-1.0, 5.0, 5.0), Vec3::X);
        let nearest = bvh.intersect(&ray, 0.0, f32::INFINITY, &[], &[], false);
        let any = bvh.intersect(&ray, 0.0, f32::INFINITY, &[], &[], true);
        assert_eq!(nearest.is_some(), any.is_some());
        assert!(Bvh::new(vec![])
            .intersect(&ray, 0.0, 1.0, &[], &[], false)
            .is_none());
    }
}
