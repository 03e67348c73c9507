//! The binned SAH builder.
//!
//! Each call partitions a slice of primitive references in place and writes its inner node into
//! a slot of a preallocated node array. A subtree over `n` primitives has at most `n − 1` inner
//! nodes, so each subtree owns exactly that many slots: the left subtree the `n_l − 1` after its
//! parent, the right subtree the `n_r − 1` after those. The two halves are disjoint slices, which
//! lets rayon build them in parallel without locks or unsafe code. Subtrees that end in leaves
//! early leave some slots unused; a final depth-first pass copies the used nodes into a dense
//! array in preorder, so a node's first child usually sits in the next cache line.

use super::{
    surface_area, Bvh, ChildRef, Node, WideNode, BVH_WIDTH, MAX_LEAF_PRIMS, SAH_BINS,
    SAH_INTERSECTION_COST, SAH_MAX_DEPTH, SAH_TRAVERSAL_COST,
};
use crate::accel::Aabb;
use crate::math::{Float, Vec3};
use rayon::prelude::*;

/// Subtrees with more primitives than this are built as parallel rayon tasks.
const PARALLEL_BUILD_MIN_PRIMS: usize = 4096;
/// Nodes with more primitives than this bin their centroids in parallel chunks.
const PARALLEL_BIN_MIN_PRIMS: usize = 1 << 16;

#[derive(Clone, Copy, Debug)]
struct PrimRef {
    bounds: Aabb,
    centroid: Vec3,
    prim_idx: u32,
}

pub(super) fn build(bounds: &[Aabb], leaf_block: u32) -> Bvh {
    build_with_sah_depth(bounds, SAH_MAX_DEPTH, leaf_block)
}

/// Builds with SAH splits above depth `sah_max_depth` and median splits below (a parameter only
/// so that tests can reach the median regime with few primitives). A leaf of `n` primitives
/// costs ⌈n / leaf_block⌉ intersection tests (see [`Bvh::leaf_block`]).
pub(super) fn build_with_sah_depth(bounds: &[Aabb], sah_max_depth: u32, leaf_block: u32) -> Bvh {
    let ctx = Ctx {
        sah_max_depth,
        leaf_block,
        // A mesh's leaves are one block: a leaf of five to eight triangles would take two
        // four-lane tests where splitting it costs one box test more, and on the benchmark's
        // height field capping leaves at one block saved 7% of the traversal instructions
        // against capping them at MAX_LEAF_PRIMS (313.8M against 338.3M under callgrind).
        max_leaf: if leaf_block > 1 {
            leaf_block as usize
        } else {
            MAX_LEAF_PRIMS
        },
    };
    let mut unbounded = Vec::new();
    let mut refs = Vec::with_capacity(bounds.len());
    for (i, b) in bounds.iter().enumerate() {
        if b.is_finite() && !b.is_empty() {
            refs.push(PrimRef {
                bounds: *b,
                centroid: 0.5 * (b.min + b.max),
                prim_idx: i as u32,
            });
        } else {
            unbounded.push(i as u32);
        }
    }
    if refs.is_empty() {
        return Bvh {
            root_bounds: Aabb::EMPTY,
            unbounded,
            leaf_block,
            ..Default::default()
        };
    }
    let mut slots = vec![Node::EMPTY; refs.len() - 1];
    let (root_bounds, root) = build_subtree(&mut refs, 0, &mut slots, 0, 0, ctx);
    let (binary, root) = compact(&slots, root);
    let (mut nodes, root) = collapse(&binary, root);
    // `collapse` reserves for half the binary nodes; a mesh tree needs fewer (119,799 of 127,183
    // on the benchmark's height field), and `BvhStats::bytes` counts the nodes in use, so the
    // spare capacity is given back to keep that count the memory held.
    nodes.shrink_to_fit();
    Bvh {
        nodes,
        prim_indices: refs.iter().map(|r| r.prim_idx).collect(),
        root_bounds,
        root,
        unbounded,
        leaf_block,
        leaf_tris: Vec::new(),
        vertex_bound: 0,
    }
}

/// The parameters every level of the build sees.
#[derive(Clone, Copy)]
struct Ctx {
    sah_max_depth: u32,
    leaf_block: u32,
    /// Largest number of primitives in one leaf.
    max_leaf: usize,
}

impl Ctx {
    /// Cost of a leaf of `n` primitives, in units of `SAH_INTERSECTION_COST`: the number of
    /// blocks of `leaf_block` it is tested in.
    #[inline]
    fn leaf_tests(&self, n: u32) -> Float {
        n.div_ceil(self.leaf_block) as Float
    }
}

/// Builds the subtree over `refs` (which start at `first` in the whole array) into `slots`
/// (which start at `slot_base`), returning its box and what it is.
fn build_subtree(
    refs: &mut [PrimRef],
    first: u32,
    slots: &mut [Node],
    slot_base: u32,
    depth: u32,
    ctx: Ctx,
) -> (Aabb, ChildRef) {
    let n = refs.len();
    let (bounds, centroid_bounds) = refs.iter().fold((Aabb::EMPTY, Aabb::EMPTY), |(b, c), r| {
        (b.union(&r.bounds), c.with_point(r.centroid))
    });
    let leaf = ChildRef {
        index: first,
        count: n as u32,
    };
    if n == 1 {
        return (bounds, leaf);
    }
    let n_left = match choose_split(
        refs,
        &bounds,
        &centroid_bounds,
        depth < ctx.sah_max_depth,
        ctx,
    ) {
        Split::Leaf => return (bounds, leaf),
        Split::Bin { axis, bin } => {
            let binning = Binning::new(&centroid_bounds);
            partition(refs, |r| binning.bin(r.centroid, axis) <= bin)
        }
        Split::Median { axis } => {
            let mid = n / 2;
            refs.select_nth_unstable_by(mid, |a, b| a.centroid[axis].total_cmp(&b.centroid[axis]));
            mid
        }
    };
    let (left_refs, right_refs) = refs.split_at_mut(n_left);
    let (node_slot, rest) = slots.split_at_mut(1);
    let (left_slots, right_slots) = rest.split_at_mut(n_left - 1);
    let left_base = slot_base + 1;
    let right_base = slot_base + n_left as u32;
    let right_first = first + n_left as u32;
    let ((lb, lc), (rb, rc)) = if n > PARALLEL_BUILD_MIN_PRIMS {
        rayon::join(
            || build_subtree(left_refs, first, left_slots, left_base, depth + 1, ctx),
            || {
                build_subtree(
                    right_refs,
                    right_first,
                    right_slots,
                    right_base,
                    depth + 1,
                    ctx,
                )
            },
        )
    } else {
        (
            build_subtree(left_refs, first, left_slots, left_base, depth + 1, ctx),
            build_subtree(
                right_refs,
                right_first,
                right_slots,
                right_base,
                depth + 1,
                ctx,
            ),
        )
    };
    let node = &mut node_slot[0];
    node.set_child(0, &lb, lc);
    node.set_child(1, &rb, rc);
    (
        bounds,
        ChildRef {
            index: slot_base,
            count: 0,
        },
    )
}

enum Split {
    Leaf,
    Bin { axis: usize, bin: usize },
    Median { axis: usize },
}

/// Where to split `refs`, or that they should stay one leaf.
fn choose_split(
    refs: &[PrimRef],
    bounds: &Aabb,
    centroid_bounds: &Aabb,
    use_sah: bool,
    ctx: Ctx,
) -> Split {
    let n = refs.len();
    let extent = centroid_bounds.max - centroid_bounds.min;
    let axis = extent.max_position();
    if extent[axis] <= 0.0 || !use_sah {
        // Coincident centroids cannot be binned, and past the SAH depth only halving keeps the
        // depth bounded; either way a small set stays a leaf.
        return if n <= ctx.max_leaf {
            Split::Leaf
        } else {
            Split::Median { axis }
        };
    }
    let binning = Binning::new(centroid_bounds);
    let bins = if n > PARALLEL_BIN_MIN_PRIMS {
        refs.par_chunks(PARALLEL_BIN_MIN_PRIMS / 4)
            .map(|chunk| binning.fill(chunk))
            .reduce(Bins::default, |a, b| a.merge(&b))
    } else {
        binning.fill(refs)
    };
    let parent_area = surface_area(bounds).max(Float::MIN_POSITIVE);
    let mut best = (Float::INFINITY, 0, 0);
    for axis in 0..3 {
        if extent[axis] <= 0.0 {
            continue;
        }
        // Sweep from the right to get the area and count of every right part, then from the
        // left to evaluate each boundary between bins `bin` and `bin + 1`.
        let mut right_area = [0.0; SAH_BINS];
        let mut right_count = [0u32; SAH_BINS];
        let (mut b, mut c) = (Aabb::EMPTY, 0);
        for bin in (1..SAH_BINS).rev() {
            b = b.union(&bins.bounds[axis][bin]);
            c += bins.count[axis][bin];
            right_area[bin] = surface_area(&b);
            right_count[bin] = c;
        }
        let (mut b, mut c) = (Aabb::EMPTY, 0);
        for bin in 0..SAH_BINS - 1 {
            b = b.union(&bins.bounds[axis][bin]);
            c += bins.count[axis][bin];
            let rc = right_count[bin + 1];
            if c == 0 || rc == 0 {
                continue;
            }
            let cost = SAH_TRAVERSAL_COST
                + SAH_INTERSECTION_COST
                    * (surface_area(&b) * ctx.leaf_tests(c)
                        + right_area[bin + 1] * ctx.leaf_tests(rc))
                    / parent_area;
            if cost < best.0 {
                best = (cost, axis, bin);
            }
        }
    }
    let leaf_cost = SAH_INTERSECTION_COST * ctx.leaf_tests(n as u32);
    if best.0 == Float::INFINITY {
        // All centroids fell into one bin on every axis (clustered with an outlier far away).
        return if n <= ctx.max_leaf {
            Split::Leaf
        } else {
            Split::Median { axis }
        };
    }
    if n <= ctx.max_leaf && leaf_cost <= best.0 {
        return Split::Leaf;
    }
    Split::Bin {
        axis: best.1,
        bin: best.2,
    }
}

/// The map from centroids to bins of one node.
struct Binning {
    origin: Vec3,
    scale: Vec3,
}

impl Binning {
    fn new(centroid_bounds: &Aabb) -> Binning {
        let extent = centroid_bounds.max - centroid_bounds.min;
        // Slightly under SAH_BINS per extent, so the largest centroid lands in the last bin
        // rather than one past it.
        let k = SAH_BINS as Float * (1.0 - 1e-5);
        let scale = Vec3::select(extent.cmpgt(Vec3::ZERO), k / extent, Vec3::ZERO);
        Binning {
            origin: centroid_bounds.min,
            scale,
        }
    }

    #[inline]
    fn bin(&self, centroid: Vec3, axis: usize) -> usize {
        let b = ((centroid[axis] - self.origin[axis]) * self.scale[axis]) as usize;
        b.min(SAH_BINS - 1)
    }

    fn fill(&self, refs: &[PrimRef]) -> Bins {
        let mut bins = Bins::default();
        for r in refs {
            for axis in 0..3 {
                let b = self.bin(r.centroid, axis);
                bins.count[axis][b] += 1;
                bins.bounds[axis][b] = bins.bounds[axis][b].union(&r.bounds);
            }
        }
        bins
    }
}

/// Per axis and bin: how many centroids fell in it and the box of their primitives.
#[derive(Clone)]
struct Bins {
    count: [[u32; SAH_BINS]; 3],
    bounds: [[Aabb; SAH_BINS]; 3],
}

impl Default for Bins {
    fn default() -> Self {
        Bins {
            count: [[0; SAH_BINS]; 3],
            bounds: [[Aabb::EMPTY; SAH_BINS]; 3],
        }
    }
}

impl Bins {
    fn merge(mut self, o: &Bins) -> Bins {
        for axis in 0..3 {
            for b in 0..SAH_BINS {
                self.count[axis][b] += o.count[axis][b];
                self.bounds[axis][b] = self.bounds[axis][b].union(&o.bounds[axis][b]);
            }
        }
        self
    }
}

/// Moves the references for which `left` holds to the front; returns how many there are.
fn partition(refs: &mut [PrimRef], left: impl Fn(&PrimRef) -> bool) -> usize {
    let mut i = 0;
    let mut j = refs.len();
    while i < j {
        if left(&refs[i]) {
            i += 1;
        } else {
            j -= 1;
            refs.swap(i, j);
        }
    }
    i
}

/// Copies the nodes reachable from `root` out of the sparse slot array into a dense one in
/// preorder (parent, then its whole first subtree, then its second).
fn compact(slots: &[Node], root: ChildRef) -> (Vec<Node>, ChildRef) {
    if root.is_leaf() {
        return (Vec::new(), root);
    }
    let mut nodes: Vec<Node> = Vec::with_capacity(slots.len());
    // (old index, parent's new index and child slot) of nodes still to copy.
    let mut todo = vec![(root.index, None::<(usize, usize)>)];
    while let Some((old, parent)) = todo.pop() {
        let new = nodes.len();
        let node = slots[old as usize];
        nodes.push(node);
        if let Some((p, c)) = parent {
            nodes[p].child[c].index = new as u32;
        }
        for c in [1, 0] {
            if !node.child[c].is_leaf() {
                todo.push((node.child[c].index, Some((new, c))));
            }
        }
    }
    (nodes, ChildRef { index: 0, count: 0 })
}

/// Turns the binary tree into a [`BVH_WIDTH`]-wide one: each node takes its two children, then
/// repeatedly replaces its inner child of largest surface area by that child's two children,
/// until it has `BVH_WIDTH` or only leaves. Nodes come out in preorder. A wide node spans at least
/// one binary level, so the depth does not grow.
fn collapse(binary: &[Node], root: ChildRef) -> (Vec<WideNode>, ChildRef) {
    if root.is_leaf() {
        return (Vec::new(), root);
    }
    let mut nodes: Vec<WideNode> = Vec::with_capacity(binary.len() / 2 + 1);
    let mut todo = vec![(root.index, None::<(usize, usize)>)];
    while let Some((old, parent)) = todo.pop() {
        let node = &binary[old as usize];
        let mut kids = [(Aabb::EMPTY, ChildRef::default()); BVH_WIDTH];
        kids[0] = (node.child_bounds(0), node.child[0]);
        kids[1] = (node.child_bounds(1), node.child[1]);
        let mut n_kids = 2;
        while n_kids < BVH_WIDTH {
            let widest = (0..n_kids)
                .filter(|&k| !kids[k].1.is_leaf())
                .max_by(|&a, &b| surface_area(&kids[a].0).total_cmp(&surface_area(&kids[b].0)));
            let Some(k) = widest else { break };
            let inner = &binary[kids[k].1.index as usize];
            kids[k] = (inner.child_bounds(0), inner.child[0]);
            kids[n_kids] = (inner.child_bounds(1), inner.child[1]);
            n_kids += 1;
        }
        let new = nodes.len();
        let mut out = WideNode::EMPTY;
        for (c, (b, child)) in kids[..n_kids].iter().enumerate() {
            out.set_child(c, b, *child);
        }
        nodes.push(out);
        if let Some((p, c)) = parent {
            nodes[p].child[c].index = new as u32;
        }
        for c in (0..n_kids).rev() {
            if !kids[c].1.is_leaf() {
                todo.push((kids[c].1.index, Some((new, c))));
            }
        }
    }
    (nodes, ChildRef { index: 0, count: 0 })
}
