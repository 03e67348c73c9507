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
            vertex_bound: usize::MAX,
            ..Default::default()
        };
    }
    let (root_bounds, binary, root) = build_binary(&mut refs, ctx);
    let (mut nodes, root, _) = collapse(&binary, root, &root_bounds, ctx);
    // `collapse` reserves for a quarter of the binary nodes, more than a tree needs (50,092 of
    // 63,592 on the benchmark's height field, with leaves of four), and `BvhStats::bytes` counts
    // the nodes in use, so the spare capacity is given back to keep that count the memory held.
    nodes.shrink_to_fit();
    Bvh {
        nodes,
        prim_indices: refs.iter().map(|r| r.prim_idx).collect(),
        root_bounds,
        root,
        unbounded,
        leaf_block,
        leaf_tri_offsets: Vec::new(),
        // No offsets until `Bvh::build_mesh` takes them: until then no mesh has the vertices
        // this bound asks for, and the mesh queries search in order.
        vertex_bound: usize::MAX,
    }
}

/// The binary tree over `refs` (not empty), which it reorders into leaf order: the box of
/// everything, the inner nodes in preorder, and what the root is.
fn build_binary(refs: &mut [PrimRef], ctx: Ctx) -> (Aabb, Vec<Node>, ChildRef) {
    let mut slots = vec![Node::EMPTY; refs.len() - 1];
    let (root_bounds, root) = build_subtree(refs, 0, &mut slots, 0, 0, ctx);
    let (binary, root) = compact(&slots, root);
    (root_bounds, binary, root)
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

/// How [`collapse`] represents a binary inner node, decided bottom-up.
#[derive(Clone, Copy)]
struct Collapse {
    /// `cost[i - 1]`: the least SAH cost of the node's subtree (not normalised by the root's
    /// area) when it may take `i` lanes of the wide node above it.
    cost: [f64; BVH_WIDTH],
    /// Given one lane: whether the subtree is merged into one leaf (rather than a wide node).
    leaf: bool,
    /// Given `i ≥ 2` lanes, `split[i - 1]`: how many of them go to the left child (the rest to
    /// the right), or 0 when `i - 1` lanes cost as little.
    split: [u8; BVH_WIDTH],
    /// As a wide node: how many of its `BVH_WIDTH` lanes go to the left child's subtree.
    node_split: u8,
    /// The run of primitives under the node, `first..first + count` (contiguous: the build
    /// partitions in place).
    first: u32,
    count: u32,
}

/// Turns the binary tree into a [`BVH_WIDTH`]-wide one of least SAH cost, by the dynamic
/// programme of Ylitie, Karras and Laine ("Efficient Incoherent Ray Traversal on GPUs Through
/// Compressed Wide BVHs", HPG 2017, §3.1). Every subtree of the binary tree can stand in its
/// parent wide node as a leaf (when it holds at most `max_leaf` primitives), as a wide node of
/// its own, or be spread over several of the parent's lanes as the forests of its children;
/// bottom-up, each binary node gets the least cost of its subtree for every number of lanes it
/// may take, and the root's wide node is then read off top-down. The cost is the SAH the tree
/// is measured by ([`super::BvhStats::sah_cost`]): each wide node's area times
/// `SAH_TRAVERSAL_COST`, each leaf's area times its blocks times `SAH_INTERSECTION_COST`.
///
/// It replaced a greedy collapse (after Wald et al., "Getting Rid of Packets", IEEE RT 2008: a
/// node adopts the children of its largest inner child until it has eight), which left the
/// benchmark's 1,000,000-triangle height field with 69,398 nodes, 58% of their lanes used;
/// Embree's tree over the same mesh has 53,118, 69% used.
///
/// Nodes come out in preorder. A wide node spans at least one binary level, so the depth does
/// not grow. Also returns the tree's SAH cost as the table has it (normalised by the root's
/// area, as [`super::BvhStats::sah_cost`] is), for the tests.
fn collapse(
    binary: &[Node],
    root: ChildRef,
    root_bounds: &Aabb,
    ctx: Ctx,
) -> (Vec<WideNode>, ChildRef, f64) {
    if root.is_leaf() {
        let cost = SAH_INTERSECTION_COST as f64 * ctx.leaf_tests(root.count) as f64;
        return (Vec::new(), root, cost);
    }
    let (c_node, c_leaf) = (SAH_TRAVERSAL_COST as f64, SAH_INTERSECTION_COST as f64);
    let leaf_cost = |area: f64, count: u32| area * c_leaf * ctx.leaf_tests(count) as f64;
    // The area of each binary node's box, which its parent records: top-down, `compact` having
    // numbered the nodes in preorder, parents before children.
    let mut area = vec![0.0f64; binary.len()];
    area[root.index as usize] = surface_area(root_bounds) as f64;
    for (n, node) in binary.iter().enumerate() {
        for c in 0..2 {
            if !node.child[c].is_leaf() {
                debug_assert!(node.child[c].index as usize > n, "preorder");
                area[node.child[c].index as usize] = surface_area(&node.child_bounds(c)) as f64;
            }
        }
    }
    // Then bottom-up.
    let mut table = vec![
        Collapse {
            cost: [0.0; BVH_WIDTH],
            leaf: false,
            split: [0; BVH_WIDTH],
            node_split: 0,
            first: 0,
            count: 0,
        };
        binary.len()
    ];
    for n in (0..binary.len()).rev() {
        let node = &binary[n];
        // Per child: its least cost given `i` lanes, and its primitive run.
        let child = |c: usize| -> ([f64; BVH_WIDTH], u32, u32) {
            let r = node.child[c];
            if r.is_leaf() {
                let cost = leaf_cost(surface_area(&node.child_bounds(c)) as f64, r.count);
                ([cost; BVH_WIDTH], r.index, r.count)
            } else {
                let t = &table[r.index as usize];
                (t.cost, t.first, t.count)
            }
        };
        let (left, first, n_left) = child(0);
        let (right, _, n_right) = child(1);
        let count = n_left + n_right;
        // `spread[i - 1]`: the least cost of the two children's subtrees over `i ≥ 2` lanes.
        let mut spread = [(f64::INFINITY, 0u8); BVH_WIDTH];
        for (i, best) in spread.iter_mut().enumerate().skip(1) {
            let lanes = i + 1;
            for k in 1..lanes {
                let cost = left[k - 1] + right[lanes - k - 1];
                if cost < best.0 {
                    *best = (cost, k as u8);
                }
            }
        }
        let area = area[n];
        let as_node = area * c_node + spread[BVH_WIDTH - 1].0;
        let as_leaf = if count as usize <= ctx.max_leaf {
            leaf_cost(area, count)
        } else {
            f64::INFINITY
        };
        let t = &mut table[n];
        t.first = first;
        t.count = count;
        t.node_split = spread[BVH_WIDTH - 1].1;
        t.leaf = as_leaf <= as_node;
        t.cost[0] = as_leaf.min(as_node);
        for (i, &(cost, k)) in spread.iter().enumerate().skip(1) {
            // More lanes only where they cost strictly less: ties keep the subtree together.
            (t.cost[i], t.split[i]) = if cost < t.cost[i - 1] {
                (cost, k)
            } else {
                (t.cost[i - 1], 0)
            };
        }
    }
    let root_entry = &table[root.index as usize];
    let cost = root_entry.cost[0] / area[root.index as usize].max(Float::MIN_POSITIVE as f64);
    if root_entry.leaf {
        let leaf = ChildRef {
            index: root_entry.first,
            count: root_entry.count,
        };
        return (Vec::new(), leaf, cost);
    }
    let mut nodes: Vec<WideNode> = Vec::with_capacity(binary.len() / 4 + 1);
    let mut todo = vec![(root.index, None::<(usize, usize)>)];
    let mut kids: Vec<(Aabb, Lane)> = Vec::with_capacity(BVH_WIDTH);
    while let Some((n, parent)) = todo.pop() {
        let node = &binary[n as usize];
        let k = table[n as usize].node_split as usize;
        kids.clear();
        lanes(
            binary,
            &table,
            node.child[0],
            node.child_bounds(0),
            k,
            &mut kids,
        );
        lanes(
            binary,
            &table,
            node.child[1],
            node.child_bounds(1),
            BVH_WIDTH - k,
            &mut kids,
        );
        debug_assert!(kids.len() <= BVH_WIDTH);
        let new = nodes.len();
        let mut out = WideNode::EMPTY;
        for (c, (b, lane)) in kids.iter().enumerate() {
            let child = match *lane {
                Lane::Leaf(leaf) => leaf,
                // Its index is set when it is emitted.
                Lane::Node(_) => ChildRef::default(),
            };
            out.set_child(c, b, child);
        }
        nodes.push(out);
        if let Some((p, c)) = parent {
            nodes[p].child[c].index = new as u32;
        }
        for (c, (_, lane)) in kids.iter().enumerate().rev() {
            if let Lane::Node(m) = *lane {
                todo.push((m, Some((new, c))));
            }
        }
    }
    (nodes, ChildRef { index: 0, count: 0 }, cost)
}

/// What a lane of a wide node holds while [`collapse`] reads the tree off its table.
#[derive(Clone, Copy)]
enum Lane {
    Leaf(ChildRef),
    /// The wide node of binary node `n`.
    Node(u32),
}

/// Appends to `out` the lanes the subtree `r` (with box `bounds`) takes when given `i` of them,
/// as [`collapse`]'s table decided.
fn lanes(
    binary: &[Node],
    table: &[Collapse],
    r: ChildRef,
    bounds: Aabb,
    i: usize,
    out: &mut Vec<(Aabb, Lane)>,
) {
    if r.is_leaf() {
        out.push((bounds, Lane::Leaf(r)));
        return;
    }
    let t = &table[r.index as usize];
    if i == 1 {
        let lane = if t.leaf {
            Lane::Leaf(ChildRef {
                index: t.first,
                count: t.count,
            })
        } else {
            Lane::Node(r.index)
        };
        out.push((bounds, lane));
    } else if t.split[i - 1] == 0 {
        lanes(binary, table, r, bounds, i - 1, out);
    } else {
        let k = t.split[i - 1] as usize;
        let node = &binary[r.index as usize];
        lanes(binary, table, node.child[0], node.child_bounds(0), k, out);
        lanes(
            binary,
            table,
            node.child[1],
            node.child_bounds(1),
            i - k,
            out,
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::accel::bvh::traverse::test_random;

    /// The greedy collapse [`collapse`] replaced: a node takes its two children, then repeatedly
    /// replaces its inner child of largest surface area by that child's two children, until it
    /// has `BVH_WIDTH` or only leaves.
    fn collapse_greedy(binary: &[Node], root: ChildRef) -> (Vec<WideNode>, ChildRef) {
        if root.is_leaf() {
            return (Vec::new(), root);
        }
        let mut nodes: Vec<WideNode> = Vec::new();
        let mut todo = vec![(root.index, None::<(usize, usize)>)];
        while let Some((old, parent)) = todo.pop() {
            let node = &binary[old as usize];
            let mut kids = vec![
                (node.child_bounds(0), node.child[0]),
                (node.child_bounds(1), node.child[1]),
            ];
            while kids.len() < BVH_WIDTH {
                let widest = (0..kids.len())
                    .filter(|&k| !kids[k].1.is_leaf())
                    .max_by(|&a, &b| surface_area(&kids[a].0).total_cmp(&surface_area(&kids[b].0)));
                let Some(k) = widest else { break };
                let inner = &binary[kids[k].1.index as usize];
                kids[k] = (inner.child_bounds(0), inner.child[0]);
                kids.push((inner.child_bounds(1), inner.child[1]));
            }
            let new = nodes.len();
            let mut out = WideNode::EMPTY;
            for (c, (b, child)) in kids.iter().enumerate() {
                out.set_child(c, b, *child);
            }
            nodes.push(out);
            if let Some((p, c)) = parent {
                nodes[p].child[c].index = new as u32;
            }
            for (c, (_, child)) in kids.iter().enumerate().rev() {
                if !child.is_leaf() {
                    todo.push((child.index, Some((new, c))));
                }
            }
        }
        (nodes, ChildRef { index: 0, count: 0 })
    }

    /// The depth of the binary tree, in edges.
    fn binary_depth(binary: &[Node], root: ChildRef) -> u32 {
        let mut depth = 0;
        let mut todo = vec![(root, 0)];
        while let Some((r, d)) = todo.pop() {
            depth = depth.max(d);
            if !r.is_leaf() {
                for c in binary[r.index as usize].child {
                    todo.push((c, d + 1));
                }
            }
        }
        depth
    }

    /// Random boxes in clusters of random sizes and spreads, so that the binary trees vary in
    /// shape (deep chains, bushy tops, leaves of every size).
    fn random_refs(case: u32) -> Vec<PrimRef> {
        let mut rnd = test_random(1000 + case);
        let n = 2 + (rnd() * 300.0) as usize;
        let mut refs = Vec::with_capacity(n);
        let mut centre = Vec3::ZERO;
        for i in 0..n {
            if rnd() < 0.1 {
                centre = Vec3::new(rnd(), rnd(), rnd()) * 100.0;
            }
            let spread = 10.0 * rnd() * rnd();
            let min = centre + Vec3::new(rnd(), rnd(), rnd()) * spread;
            let bounds = Aabb {
                min,
                max: min + Vec3::new(rnd(), rnd(), rnd()) * 3.0,
            };
            refs.push(PrimRef {
                bounds,
                centroid: 0.5 * (bounds.min + bounds.max),
                prim_idx: i as u32,
            });
        }
        refs
    }

    #[test]
    fn the_collapse_costs_no_more_than_the_greedy_one_and_says_what_it_costs() {
        // Over random binary trees, for the generic trees (leaves costed per primitive, up to
        // MAX_LEAF_PRIMS) and the mesh trees (per block of four or eight, up to one block): the tree the
        // dynamic programme reads off is a valid tree whose SAH cost, measured afresh by
        // `Bvh::stats`, is the optimum its table computed, and no worse than the greedy
        // collapse's (which is one of the trees the programme chooses among).
        let (mut n_better, mut n_cases) = (0, 0);
        for case in 0..200 {
            for leaf_block in [
                1,
                super::super::MESH_LEAF_BLOCK_VEC4,
                super::super::MESH_LEAF_BLOCK_AVX2,
            ] {
                let mut refs = random_refs(case);
                let ctx = Ctx {
                    sah_max_depth: SAH_MAX_DEPTH,
                    leaf_block,
                    max_leaf: if leaf_block > 1 {
                        leaf_block as usize
                    } else {
                        MAX_LEAF_PRIMS
                    },
                };
                let (root_bounds, binary, root) = build_binary(&mut refs, ctx);
                let tree = |(nodes, root): (Vec<WideNode>, ChildRef)| Bvh {
                    nodes,
                    prim_indices: refs.iter().map(|r| r.prim_idx).collect(),
                    root_bounds,
                    root,
                    leaf_block,
                    ..Default::default()
                };
                let (nodes, wide_root, table_cost) = collapse(&binary, root, &root_bounds, ctx);
                let optimal = tree((nodes, wide_root));
                let greedy = tree(collapse_greedy(&binary, root));
                let bounds: Vec<Aabb> = {
                    let mut b = vec![Aabb::EMPTY; refs.len()];
                    for r in &refs {
                        b[r.prim_idx as usize] = r.bounds;
                    }
                    b
                };
                super::super::tests::check_structure(&optimal, &bounds);
                let (o, g) = (optimal.stats(), greedy.stats());
                assert!(o.max_leaf_prims <= ctx.max_leaf, "case {case}: {o:?}");
                assert!(o.depth <= binary_depth(&binary, root), "case {case}: {o:?}");
                // The same terms (f64 sums of f32 areas) summed in another order: equal up to
                // a few units in the last place of the sum.
                let close = |a: f64, b: f64| (a - b).abs() <= 1e-9 * a.abs().max(b.abs());
                assert!(
                    close(o.sah_cost, table_cost),
                    "case {case}: {o:?} {table_cost}"
                );
                assert!(
                    o.sah_cost <= g.sah_cost * (1.0 + 1e-9),
                    "case {case}: {o:?} {g:?}"
                );
                n_better += (o.sah_cost < g.sah_cost * (1.0 - 1e-6)) as u32;
                n_cases += 1;
            }
        }
        // The greedy tree is seldom optimal, so the comparison means something.
        assert!(
            n_better * 2 > n_cases,
            "{n_better} of {n_cases} cases better"
        );
    }
}
