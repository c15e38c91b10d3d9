//! Top-down binned SAH builder producing the binary tree (`obvhs`' [`Bvh2`]
//! layout) that `bvh2_to_cwbvh` collapses into the 8-wide traversal tree.
//!
//! Each node takes the centroid bounds of its primitives, sorts them into
//! [`BINS`] equal bins along the longest axis of those bounds, and splits
//! after the bin that minimises the surface-area heuristic
//! `left area × left count + right area × right count`. Every leaf holds one
//! primitive (the converter's requirement; it groups up to 3 per 8-wide
//! leaf itself).
//!
//! Guarantees, whatever the boxes (duplicates, triangles at one spot, nested
//! boxes, ordinary meshes):
//!
//! * the depth is at most [`MAX_DEPTH`]: a node whose SAH split could leave a
//!   child too deep to finish by halving within that bound is split at the
//!   median centroid instead. So a chain of lopsided SAH splits (nested
//!   boxes) cannot grow the tree past [`MAX_DEPTH`], and every primitive is
//!   visited at most `MAX_DEPTH` times: O(n log n) for n ≤ 2³² (with
//!   `log n ≤ 32 ≤ MAX_DEPTH`);
//! * ranges whose centroids all coincide (duplicate faces) are split in the
//!   middle by index, giving a balanced subtree;
//! * no recursion (an explicit stack, at most `MAX_DEPTH + 1` deep), no
//!   randomness, no floating-point division by zero reaching an index: the
//!   same boxes give the same tree, and finite boxes never panic.

use glam::Vec3A;
use obvhs::aabb::Aabb;
use obvhs::bvh2::node::Bvh2Node;
use obvhs::bvh2::{Bvh2, DEFAULT_MAX_STACK_DEPTH};

/// Bins along the split axis.
const BINS: usize = 32;

/// The tree's depth bound (edges from the root to the deepest leaf). The
/// 8-wide tree is about a third as deep and its traversal stack holds 32
/// groups, so 64 leaves room; ordinary SAH trees of millions of triangles
/// stay well below it, so the bound only changes pathological input.
pub(super) const MAX_DEPTH: usize = 64;

/// From this many primitives the root's two subtrees are built on two
/// threads. The tree is the same either way, and so is its node layout:
/// it depends on the count, not on the threads available.
const TWO_THREADS_FROM: usize = 1 << 16;

/// The boxes and their centroids.
#[derive(Clone, Copy)]
struct Input<'a> {
    aabbs: &'a [Aabb],
    centroids: &'a [Vec3A],
}

/// Bounds of a set of primitives: of their boxes and of their centroids.
#[derive(Clone, Copy)]
struct Bounds {
    boxes: Aabb,
    centroids: Aabb,
}

impl Bounds {
    const EMPTY: Bounds = Bounds {
        boxes: Aabb {
            min: Vec3A::MAX,
            max: Vec3A::MIN,
        },
        centroids: Aabb {
            min: Vec3A::MAX,
            max: Vec3A::MIN,
        },
    };

    fn of(input: Input, primitives: &[u32]) -> Bounds {
        let mut b = Bounds::EMPTY;
        for &i in primitives {
            b.add(input, i);
        }
        b
    }

    fn add(&mut self, input: Input, i: u32) {
        self.boxes = self.boxes.union(&input.aabbs[i as usize]);
        let c = input.centroids[i as usize];
        self.centroids = Aabb {
            min: self.centroids.min.min(c),
            max: self.centroids.max.max(c),
        };
    }

    fn union(&self, other: &Bounds) -> Bounds {
        Bounds {
            boxes: self.boxes.union(&other.boxes),
            centroids: self.centroids.union(&other.centroids),
        }
    }
}

/// A range of primitives still to be split, and the node it becomes; its
/// bounds when the parent's split already knew them.
struct Task {
    node: usize,
    start: usize,
    end: usize,
    depth: usize,
    bounds: Option<Bounds>,
}

/// The binary BVH of `aabbs` (finite boxes), one primitive per leaf: leaf
/// `first_index` points into `primitive_indices`, which maps to indices
/// into `aabbs`. Children follow their parents in `nodes`.
pub(super) fn build(aabbs: &[Aabb]) -> Bvh2 {
    let n = aabbs.len();
    if n == 0 {
        return Bvh2::default();
    }
    let centroids: Vec<Vec3A> = aabbs.iter().map(Aabb::center).collect();
    let input = Input {
        aabbs,
        centroids: &centroids,
    };
    let mut order: Vec<u32> = (0..n as u32).collect();
    let bounds = Bounds::of(input, &order);
    let (nodes, deepest) = if n < TWO_THREADS_FROM {
        subtree(input, &mut order, 0, 0, Some(bounds))
    } else {
        let (mid, children) = split(input, &mut order, bounds, 0);
        let [left_bounds, right_bounds] = match children {
            Some([l, r]) => [Some(l), Some(r)],
            None => [None, None],
        };
        let (left_order, right_order) = order.split_at_mut(mid);
        let (left, right) = std::thread::scope(|scope| {
            let right = scope.spawn(|| subtree(input, right_order, mid, 1, right_bounds));
            let left = subtree(input, left_order, 0, 1, left_bounds);
            match right.join() {
                Ok(right) => (left, right),
                Err(panic) => std::panic::resume_unwind(panic),
            }
        });
        (join(bounds.boxes, left.0, right.0), left.1.max(right.1))
    };
    debug_assert_eq!(nodes.len(), 2 * n - 1);
    Bvh2 {
        nodes,
        primitive_indices: order,
        children_are_ordered_after_parents: true,
        max_depth: DEFAULT_MAX_STACK_DEPTH.max(deepest + 1),
        ..Bvh2::default()
    }
}

/// One node list from a root box and its two subtrees (each with its root
/// at 0): the root, the two subtree roots, the rest of the left subtree,
/// the rest of the right one.
fn join(root: Aabb, left: Vec<Bvh2Node>, right: Vec<Bvh2Node>) -> Vec<Bvh2Node> {
    let (l, r) = (left.len(), right.len());
    let left_index = |j: u32| if j == 0 { 1 } else { 2 + j };
    let right_index = |j: u32| if j == 0 { 2 } else { 1 + l as u32 + j };
    let relink = |node: &Bvh2Node, index: &dyn Fn(u32) -> u32| {
        let mut node = *node;
        if node.prim_count == 0 {
            node.first_index = index(node.first_index);
        }
        node
    };
    let mut nodes = Vec::with_capacity(1 + l + r);
    nodes.push(Bvh2Node::new(root, 0, 1));
    nodes.push(relink(&left[0], &left_index));
    nodes.push(relink(&right[0], &right_index));
    nodes.extend(left[1..].iter().map(|n| relink(n, &left_index)));
    nodes.extend(right[1..].iter().map(|n| relink(n, &right_index)));
    nodes
}

/// The subtree over `order` (which is `primitive_indices[offset..]`), root
/// at `depth`, as a node list with its root at 0 (leaf indices are global),
/// and its deepest leaf's depth.
fn subtree(
    input: Input,
    order: &mut [u32],
    offset: usize,
    depth: usize,
    bounds: Option<Bounds>,
) -> (Vec<Bvh2Node>, usize) {
    let mut nodes = Vec::with_capacity(2 * order.len() - 1);
    nodes.push(Bvh2Node::default());
    let mut deepest = 0;
    let mut stack = vec![Task {
        node: 0,
        start: 0,
        end: order.len(),
        depth,
        bounds,
    }];
    while let Some(task) = stack.pop() {
        deepest = deepest.max(task.depth);
        let range = &mut order[task.start..task.end];
        let bounds = task.bounds.unwrap_or_else(|| Bounds::of(input, range));
        if range.len() == 1 {
            nodes[task.node] = Bvh2Node::new(bounds.boxes, 1, (offset + task.start) as u32);
            continue;
        }
        let (left_count, children) = split(input, range, bounds, task.depth);
        let mid = task.start + left_count;
        let left = nodes.len();
        nodes.push(Bvh2Node::default());
        nodes.push(Bvh2Node::default());
        nodes[task.node] = Bvh2Node::new(bounds.boxes, 0, left as u32);
        // The left child is built first (popped first): depth-first order.
        stack.push(Task {
            node: left + 1,
            start: mid,
            end: task.end,
            depth: task.depth + 1,
            bounds: children.map(|[_, r]| r),
        });
        stack.push(Task {
            node: left,
            start: task.start,
            end: mid,
            depth: task.depth + 1,
            bounds: children.map(|[l, _]| l),
        });
    }
    (nodes, deepest)
}

/// `⌈log₂ count⌉`: the depth a subtree of `count` leaves needs when halved.
fn halving_depth(count: usize) -> usize {
    count.next_power_of_two().trailing_zeros() as usize
}

/// Reorders `range` (at least 2 primitives at `depth`, with `bounds`) into
/// a left and a right part; returns the left part's length, in
/// `1..range.len()`, and both parts' bounds when the SAH split found them.
fn split(
    input: Input,
    range: &mut [u32],
    bounds: Bounds,
    depth: usize,
) -> (usize, Option<[Bounds; 2]>) {
    let count = range.len();
    let extent = bounds.centroids.diagonal();
    let axis = if extent.x >= extent.y && extent.x >= extent.z {
        0
    } else if extent.y >= extent.z {
        1
    } else {
        2
    };
    // All centroids equal (duplicates, or boxes centred on one point): no
    // axis tells them apart, halve by index.
    if extent[axis] <= 0.0 || extent[axis].is_nan() {
        return (count / 2, None);
    }
    let centroids = input.centroids;
    let median = |range: &mut [u32]| {
        let mid = count / 2;
        range.select_nth_unstable_by(mid, |&a, &b| {
            centroids[a as usize][axis].total_cmp(&centroids[b as usize][axis])
        });
        (mid, None)
    };
    // A SAH child may hold up to count − 1 primitives; if halving those
    // could overrun the depth bound, take the median now.
    if depth + 1 + halving_depth(count - 1) > MAX_DEPTH {
        return median(range);
    }
    let scale = BINS as f32 / extent[axis];
    if !scale.is_finite() {
        return median(range);
    }
    let origin = bounds.centroids.min[axis];
    let bin_of = |i: u32| {
        // Saturating casts: NaN → 0 and +∞ → usize::MAX, clamped below.
        (((centroids[i as usize][axis] - origin) * scale) as usize).min(BINS - 1)
    };
    let mut counts = [0usize; BINS];
    let mut bins = [Bounds::EMPTY; BINS];
    for &i in range.iter() {
        let b = bin_of(i);
        counts[b] += 1;
        bins[b].add(input, i);
    }
    // right[k]: bounds and count of bins k.. (k ≥ 1).
    let mut right = [(Bounds::EMPTY, 0usize); BINS];
    for k in (1..BINS).rev() {
        let (above, above_count) = if k + 1 < BINS {
            right[k + 1]
        } else {
            (Bounds::EMPTY, 0)
        };
        right[k] = (above.union(&bins[k]), above_count + counts[k]);
    }
    let (mut left, mut left_count) = (Bounds::EMPTY, 0usize);
    let mut best: Option<(f32, usize, Bounds)> = None;
    for k in 0..BINS - 1 {
        left_count += counts[k];
        left = left.union(&bins[k]);
        let (right_bounds, right_count) = right[k + 1];
        if left_count == 0 || right_count == 0 {
            continue;
        }
        let cost = left_count as f32 * left.boxes.half_area()
            + right_count as f32 * right_bounds.boxes.half_area();
        // Strictly lower: on equal costs the first (leftmost) split stays.
        if cost.is_finite() && best.is_none_or(|(c, _, _)| cost < c) {
            best = Some((cost, k, left));
        }
    }
    let Some((_, last_left_bin, left)) = best else {
        return median(range);
    };
    // Two-pointer partition by bin; both sides are non-empty since the
    // split was chosen with both counts positive.
    let (mut i, mut j) = (0, count);
    while i < j {
        if bin_of(range[i]) <= last_left_bin {
            i += 1;
        } else {
            j -= 1;
            range.swap(i, j);
        }
    }
    debug_assert!(i > 0 && i < count);
    (i, Some([left, right[last_left_bin + 1].0]))
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Vec3Swizzles;
    use obvhs::BvhBuildParams;
    use obvhs::bvh2::reinsertion::ReinsertionOptimizer;
    use obvhs::ploc::PlocBuilder;

    /// Longest root-to-leaf path in edges, without recursion.
    fn depth(bvh: &Bvh2) -> usize {
        let mut deepest = 0;
        let mut stack = vec![(0usize, 0usize)];
        while let Some((i, d)) = stack.pop() {
            let node = &bvh.nodes[i];
            deepest = deepest.max(d);
            if node.prim_count == 0 {
                let c = node.first_index as usize;
                stack.extend([(c, d + 1), (c + 1, d + 1)]);
            }
        }
        deepest
    }

    /// Every node reachable once, children after parents, boxes containing
    /// their children's and their primitive's, each primitive in one leaf.
    fn assert_well_formed(bvh: &Bvh2, aabbs: &[Aabb]) {
        let n = aabbs.len();
        assert_eq!(bvh.nodes.len(), 2 * n - 1);
        let mut seen_node = vec![false; bvh.nodes.len()];
        let mut seen_prim = vec![false; n];
        let mut stack = vec![0usize];
        let contains = |outer: &Aabb, inner: &Aabb| {
            outer.min.cmple(inner.min).all() && outer.max.cmpge(inner.max).all()
        };
        while let Some(i) = stack.pop() {
            assert!(!seen_node[i], "node {i} twice");
            seen_node[i] = true;
            let node = &bvh.nodes[i];
            if node.prim_count == 0 {
                let c = node.first_index as usize;
                assert!(c > i, "children before their parent");
                for child in [c, c + 1] {
                    assert!(contains(node.aabb(), bvh.nodes[child].aabb()));
                    stack.push(child);
                }
            } else {
                assert_eq!(node.prim_count, 1);
                let p = bvh.primitive_indices[node.first_index as usize] as usize;
                assert!(!seen_prim[p], "primitive {p} twice");
                seen_prim[p] = true;
                assert!(contains(node.aabb(), &aabbs[p]));
            }
        }
        assert!(seen_node.iter().all(|&s| s), "an unreachable node");
        assert!(seen_prim.iter().all(|&s| s), "a primitive is missing");
    }

    /// Σ over inner nodes of their half area, over the root's, plus the
    /// leaves': the SAH cost with unit traversal and intersection costs.
    fn sah_cost(bvh: &Bvh2) -> f64 {
        let total: f64 = bvh.nodes.iter().map(|n| n.aabb().half_area() as f64).sum();
        total / bvh.nodes[0].aabb().half_area() as f64
    }

    fn triangle_box(a: Vec3A, b: Vec3A, c: Vec3A) -> Aabb {
        Aabb::new(a.min(b).min(c), a.max(b).max(c))
    }

    /// A deterministic stream in [0, 1).
    fn lcg(state: &mut u64) -> f32 {
        *state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (*state >> 40) as f32 / (1u64 << 24) as f32
    }

    /// Ordinary inputs: a random soup, a tessellated sphere (with the
    /// identical boxes of each quad's two triangles) and a tiny room.
    fn ordinary_inputs() -> Vec<Vec<Aabb>> {
        let mut state = 7;
        let soup = (0..20_000)
            .map(|_| {
                let p = Vec3A::new(lcg(&mut state), lcg(&mut state), lcg(&mut state)) * 100.0;
                let e = Vec3A::new(lcg(&mut state), lcg(&mut state), lcg(&mut state));
                triangle_box(p, p + e, p + e.zxy())
            })
            .collect();
        let mut sphere = Vec::new();
        let point = |i: usize, j: usize| {
            let (t, p) = (i as f32 * 0.05, j as f32 * 0.05);
            Vec3A::new(t.sin() * p.cos(), t.cos(), t.sin() * p.sin()) * 10.0
        };
        for i in 0..60 {
            for j in 0..120 {
                let b = triangle_box(point(i, j), point(i + 1, j), point(i + 1, j + 1));
                sphere.push(b.union(&triangle_box(
                    point(i, j),
                    point(i, j + 1),
                    point(i + 1, j + 1),
                )));
                sphere.push(b);
            }
        }
        let room = (0..12)
            .map(|i| {
                let o = Vec3A::splat((i / 2) as f32);
                Aabb::new(o, o + Vec3A::new(1.0, 1.0, 0.0))
            })
            .collect();
        vec![soup, sphere, room]
    }

    /// The inputs on which obvhs' PLOC merged one pair per pass (a chain as
    /// deep as the input, built in quadratic time): identical boxes, nested
    /// ones (one corner shared, and concentric), and duplicates among an
    /// ordinary soup. The tree stays within the depth bound and is as
    /// shallow as halving where nothing tells the boxes apart.
    #[test]
    fn ties_and_nesting_give_a_shallow_tree() {
        let n = 5000;
        let same = vec![Aabb::new(Vec3A::ZERO, Vec3A::ONE); n];
        let nested = (0..n)
            .map(|i| Aabb::new(Vec3A::ZERO, Vec3A::splat(1.0 + i as f32 * 1e-3)))
            .collect();
        let concentric = (0..n)
            .map(|i| {
                let r = Vec3A::splat(1.0 + i as f32 * 1e-3);
                Aabb::new(-r, r)
            })
            .collect();
        // Exponentially spaced nested boxes: every binned split is 1 against
        // the rest until the depth bound takes over.
        let exponential = (0..n)
            .map(|i| Aabb::new(Vec3A::ZERO, Vec3A::splat(0.999f32.powi(i as i32))))
            .collect();
        let mut mixed = ordinary_inputs().swap_remove(0);
        mixed.extend(std::iter::repeat_n(mixed[17], n));
        let halving = halving_depth(n);
        for (name, aabbs, bound) in [
            ("same", same, halving),
            ("concentric", concentric, halving),
            ("nested", nested, MAX_DEPTH),
            ("exponential", exponential, MAX_DEPTH),
            ("mixed", mixed, MAX_DEPTH),
        ] {
            let bvh = build(&aabbs);
            assert_well_formed(&bvh, &aabbs);
            let d = depth(&bvh);
            eprintln!("{name}: depth {d}");
            assert!(d <= bound, "{name}: depth {d} > {bound}");
            assert!(bvh.max_depth <= DEFAULT_MAX_STACK_DEPTH);
        }
    }

    /// On ordinary input the tree is well formed, deterministic, and about
    /// as good as obvhs' PLOC with reinsertion by the SAH measure.
    #[test]
    fn ordinary_input_gives_a_good_tree() {
        let params = BvhBuildParams::medium_build();
        for aabbs in ordinary_inputs() {
            let bvh = build(&aabbs);
            assert_well_formed(&bvh, &aabbs);
            let again = build(&aabbs);
            assert_eq!(bvh.primitive_indices, again.primitive_indices);
            let mut ploc = PlocBuilder::with_capacity(aabbs.len()).build(
                params.ploc_search_distance,
                &aabbs,
                (0..aabbs.len() as u32).collect(),
                params.sort_precision,
                params.search_depth_threshold,
            );
            ReinsertionOptimizer::default().run(&mut ploc, params.reinsertion_batch_ratio, None);
            let (ours, theirs) = (sah_cost(&bvh), sah_cost(&ploc));
            eprintln!(
                "{} boxes: SAH cost {ours:.1}, PLOC {theirs:.1}",
                aabbs.len()
            );
            assert!(
                ours <= 1.1 * theirs,
                "SAH cost {ours} against PLOC {theirs}"
            );
        }
    }

    /// Above [`TWO_THREADS_FROM`] the root's subtrees are built on two
    /// threads: the same tree as one thread builds, well formed and shallow
    /// on a million duplicates and a hundred thousand nested boxes.
    #[test]
    fn two_threads_give_the_one_thread_tree() {
        let mut state = 3;
        let soup: Vec<Aabb> = (0..100_000)
            .map(|_| {
                let p = Vec3A::new(lcg(&mut state), lcg(&mut state), lcg(&mut state)) * 100.0;
                Aabb::new(p, p + Vec3A::new(lcg(&mut state), 0.5, 0.0))
            })
            .collect();
        let duplicates = vec![Aabb::new(Vec3A::ZERO, Vec3A::ONE); 1_000_000];
        let nested = (0..100_000)
            .map(|i| Aabb::new(Vec3A::ZERO, Vec3A::splat(1.0 + i as f32 * 1e-4)))
            .collect();
        for aabbs in [soup, duplicates, nested] {
            let bvh = build(&aabbs);
            assert_well_formed(&bvh, &aabbs);
            let d = depth(&bvh);
            assert!(d <= MAX_DEPTH, "depth {d}");
            let centroids: Vec<Vec3A> = aabbs.iter().map(Aabb::center).collect();
            let input = Input {
                aabbs: &aabbs,
                centroids: &centroids,
            };
            let mut order: Vec<u32> = (0..aabbs.len() as u32).collect();
            let (nodes, deepest) = subtree(input, &mut order, 0, 0, None);
            assert_eq!(order, bvh.primitive_indices);
            assert_eq!(deepest, d);
            let one = Bvh2 {
                nodes,
                primitive_indices: order,
                ..Bvh2::default()
            };
            assert!((sah_cost(&one) - sah_cost(&bvh)).abs() <= 1e-9 * sah_cost(&bvh));
            assert_eq!(depth(&one), d);
        }
    }

    #[test]
    fn empty_single_and_flat() {
        assert!(build(&[]).nodes.is_empty());
        let one = build(&[Aabb::new(Vec3A::ZERO, Vec3A::ONE)]);
        assert_eq!((one.nodes.len(), one.nodes[0].prim_count), (1, 1));
        // Flat and point boxes, centroids differing by one ulp.
        let flat: Vec<_> = (0..1000)
            .map(|i| {
                let p = Vec3A::new(1.0 + i as f32 * f32::EPSILON, 1.0, 1.0);
                Aabb::new(p, p)
            })
            .collect();
        let bvh = build(&flat);
        assert_well_formed(&bvh, &flat);
        assert!(depth(&bvh) <= MAX_DEPTH);
    }
}
