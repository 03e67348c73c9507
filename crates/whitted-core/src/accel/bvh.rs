//! A bounding volume hierarchy over the primitives of one group.
//!
//! [`Bvh`] is a binary tree of axis-aligned boxes built with the surface area heuristic over
//! binned centroids (Wald, "On fast Construction of SAH-based Bounding Volume Hierarchies", IEEE
//! RT 2007; Tungsten's `BinnedSahSplitter`) as a binary tree, which is then collapsed into an
//! 8-wide tree ([`BVH_WIDTH`]): each 256-byte [`WideNode`] holds the boxes of up to eight
//! children in structure-of-arrays order, so that one ray is tested against all eight with the
//! same few vector instructions (glam's `Vec4` on the SSE2 every x86-64 has, two halves per
//! plane). Mesh queries also run as an AVX2 copy chosen at run time ([`simd`]), whose box test
//! takes the eight lanes in one 256-bit vector. Leaves are not nodes: a child slot refers either
//! to another node or to a run of primitive indices. A mesh's own tree ([`Bvh::build_mesh`],
//! searched by [`mesh`]) costs its leaves in blocks of [`mesh_leaf_block`] triangles, the four or
//! eight its SIMD leaf test takes at once, and keeps the byte offsets of each leaf's vertices in
//! leaf order.
//! Collapsing takes, of all the 8-wide trees the binary tree can be read as, the one of least SAH
//! cost (the dynamic programme of Ylitie, Karras and Laine, HPG 2017; see `build::collapse`).
//! Packets of eight neighbouring rays can be traced through a mesh's tree at once ([`packet`]),
//! with the same answers as one at a time.
//!
//! Traversal ([`Bvh::intersect`]) visits the nearer child first and skips any subtree whose entry
//! distance lies beyond the closest hit so far; [`Bvh::occluded`] stops at the first blocker.
//! Primitives with unbounded or empty boxes (infinite planes) are kept out of the tree and tested
//! linearly on every query.
//!
//! *Invariants:*
//! - every primitive index appears exactly once, either in a leaf or in the unbounded list;
//! - every node's child box contains the boxes of all primitives below that child;
//! - the depth is at most [`MAX_DEPTH`], so the fixed-size traversal stack can never overflow
//!   (below [`SAH_MAX_DEPTH`] levels the builder splits by SAH, deeper it splits at the median).
//!
//! The queries take the same closures as [`crate::Accel::Linear`], which makes the two-level
//! scene work unchanged: the top-level closure for an instance transforms the ray and queries the
//! instanced group's own BVH, shared by every instance of it.

mod build;
pub mod mesh;
pub mod packet;
pub mod simd;
mod traverse;

use crate::accel::Aabb;
use crate::math::{Float, Vec3};
use crate::shape::Mesh;

/// Cost of visiting one node, relative to [`SAH_INTERSECTION_COST`].
pub const SAH_TRAVERSAL_COST: Float = 1.0;
/// Cost of intersecting one primitive.
pub const SAH_INTERSECTION_COST: Float = 1.0;
/// Number of centroid bins per axis the SAH is evaluated over.
pub const SAH_BINS: usize = 16;
/// Largest number of primitives in one leaf of a generic tree (a mesh's tree: [`mesh_leaf_block`]).
pub const MAX_LEAF_PRIMS: usize = 8;
/// Depth below which splits follow the SAH; deeper splits are at the median, which halves the
/// primitive count at each level and so bounds the depth.
pub const SAH_MAX_DEPTH: u32 = 64;
/// Bound on the depth of any tree: [`SAH_MAX_DEPTH`] levels plus at most 32 median halvings of a
/// `u32` count of primitives.
pub const MAX_DEPTH: u32 = SAH_MAX_DEPTH + 33;
/// Most entries a traversal's stack of subtrees still to visit can hold: each level of the tree
/// leaves at most seven siblings on it, and the closest-hit traversals push all eight children
/// of the last level before they take the nearest off. The single-ray traversals
/// (`traverse.rs`) and the packet traversals (`packet.rs`) size their stacks by it.
pub(crate) const MAX_STACK_ENTRIES: usize = (BVH_WIDTH - 1) * MAX_DEPTH as usize + 2;

/// What a child slot of a node refers to.
///
/// `count == 0` means an inner node at index `index`; otherwise a leaf holding the `count`
/// primitives `prim_indices[index..index + count]`.
///
/// Aligned to its size, eight bytes: the traversal then reads a child's two words into
/// general registers, where it tests and scales them. With the alignment of a `u32` it read
/// the pair into a vector register and extracted each word from there, two instructions more
/// on the path from one node's box test to the next node's. (A closest-hit traversal stack
/// entry is 16 bytes instead of 12.) On one thread the height field's shadow rays ran 13%
/// faster and its primary rays 3% (median of five runs of `bvh_bench` each, against 1% and
/// 0.1% fewer instructions under callgrind), the glass dragon's rays about 5% faster.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
#[repr(C, align(8))]
pub(crate) struct ChildRef {
    pub(crate) index: u32,
    pub(crate) count: u32,
}

impl ChildRef {
    #[inline]
    pub(crate) fn is_leaf(self) -> bool {
        self.count != 0
    }
}

/// An inner node of the binary tree the builder makes: the boxes of its two children and what
/// they are.
#[derive(Clone, Copy, Debug, PartialEq)]
#[repr(C, align(64))]
pub(crate) struct Node {
    /// Lower corners of the two children's boxes, per axis: `lo[axis][child]`.
    pub(crate) lo: [[Float; 2]; 3],
    /// Upper corners, `hi[axis][child]`.
    pub(crate) hi: [[Float; 2]; 3],
    pub(crate) child: [ChildRef; 2],
}

impl Node {
    /// The box of child `c`.
    pub(crate) fn child_bounds(&self, c: usize) -> Aabb {
        Aabb {
            min: Vec3::new(self.lo[0][c], self.lo[1][c], self.lo[2][c]),
            max: Vec3::new(self.hi[0][c], self.hi[1][c], self.hi[2][c]),
        }
    }

    fn set_child(&mut self, c: usize, bounds: &Aabb, child: ChildRef) {
        for axis in 0..3 {
            self.lo[axis][c] = bounds.min[axis];
            self.hi[axis][c] = bounds.max[axis];
        }
        self.child[c] = child;
    }

    const EMPTY: Node = Node {
        lo: [[0.0; 2]; 3],
        hi: [[0.0; 2]; 3],
        child: [ChildRef { index: 0, count: 0 }; 2],
    };
}

/// Children per inner node of the traversed tree. Eight, as Embree uses on AVX2 machines: the
/// box test of one node is one pass over eight lanes (one 256-bit vector per slab plane in the
/// AVX2 copy of the mesh queries, two 128-bit halves in baseline code), and a ray reaches a leaf
/// through fewer nodes than in a 4-wide tree (the benchmark's tree is 7 levels deep instead of
/// 11). On its 1,000,000-triangle height field, against the 4-wide tree, on one thread: 265.9M →
/// 232.2M traversal instructions under callgrind, primary rays 16% and shadow rays 24% faster,
/// at 2.4 more bytes per triangle (benches/results/2026-12-18-vm-bvh-vs-embree.md). Eight lanes
/// as two 128-bit halves alone, without the AVX2 box test, were slower than four (269.9M).
pub const BVH_WIDTH: usize = 8;

/// An inner node of the traversed tree: up to [`BVH_WIDTH`] children's boxes, per axis and
/// lane, and what the children are. Unused lanes hold an inverted box (lo = +∞, hi = −∞), which
/// every ray misses. 256 bytes, four cache lines.
#[derive(Clone, Copy, Debug, PartialEq)]
#[repr(C, align(64))]
pub struct WideNode {
    /// The six slab planes per lane: `planes[axis][lane]` is the lower corner on `axis`,
    /// `planes[3 + axis][lane]` the upper. One array rather than two so that the traversal
    /// picks a ray's near and far plane by index (`axis + 3·negative`) instead of branching.
    pub(crate) planes: [[Float; BVH_WIDTH]; 6],
    pub(crate) child: [ChildRef; BVH_WIDTH],
}

impl WideNode {
    const EMPTY: WideNode = WideNode {
        planes: [
            [Float::INFINITY; BVH_WIDTH],
            [Float::INFINITY; BVH_WIDTH],
            [Float::INFINITY; BVH_WIDTH],
            [Float::NEG_INFINITY; BVH_WIDTH],
            [Float::NEG_INFINITY; BVH_WIDTH],
            [Float::NEG_INFINITY; BVH_WIDTH],
        ],
        // Inner node 0, the root, which every tree with a node has: whatever lane a traversal
        // followed, the node it reads would be in bounds ([`Bvh::inner`]). (The box test never
        // passes an unused lane of a ray that reaches the tree.)
        child: [ChildRef { index: 0, count: 0 }; BVH_WIDTH],
    };

    /// The box of lane `c`.
    pub(crate) fn child_bounds(&self, c: usize) -> Aabb {
        let p = &self.planes;
        Aabb {
            min: Vec3::new(p[0][c], p[1][c], p[2][c]),
            max: Vec3::new(p[3][c], p[4][c], p[5][c]),
        }
    }

    /// Whether lane `c` holds a child.
    pub(crate) fn used(&self, c: usize) -> bool {
        self.planes[0][c] <= self.planes[3][c]
    }

    fn set_child(&mut self, c: usize, bounds: &Aabb, child: ChildRef) {
        for axis in 0..3 {
            self.planes[axis][c] = bounds.min[axis];
            self.planes[3 + axis][c] = bounds.max[axis];
        }
        self.child[c] = child;
    }
}

/// A BVH over primitives `0..n`, built from their boxes.
#[derive(Clone, Debug, Default)]
pub struct Bvh {
    /// The inner nodes, root first, each subtree contiguous in depth-first order.
    pub(crate) nodes: Vec<WideNode>,
    /// Primitive indices in leaf order.
    pub(crate) prim_indices: Vec<u32>,
    /// The box of everything in the tree and what the root is (a node, or a single leaf).
    pub(crate) root_bounds: Aabb,
    pub(crate) root: ChildRef,
    /// Primitives whose boxes are unbounded or empty, tested on every query.
    pub(crate) unbounded: Vec<u32>,
    /// How many primitives a leaf test handles at once, which the SAH counts a leaf's cost in:
    /// 1 for the generic queries, which test one primitive at a time, and [`mesh_leaf_block`]
    /// for a mesh's own tree, whose leaves are tested four or eight triangles at a time on SIMD
    /// lanes.
    pub(crate) leaf_block: u32,
    /// For a mesh's tree ([`Bvh::build_mesh`]): the vertices of each triangle in leaf order,
    /// as byte offsets into the mesh's positions (vertex index times
    /// [`VERTEX_STRIDE`]): `leaf_tri_offsets[i] = mesh.indices[prim_indices[i]]` times the
    /// stride, so that a leaf reads its triangles' vertices from one contiguous run instead of
    /// going through `prim_indices` to scattered entries of the mesh's index buffer, and adds
    /// each offset to the positions' address without scaling it (which saved one instruction
    /// per vertex, 1.2% of the height field's primary-ray instructions and 2.0% of the glass
    /// dragon's reflection rays' under callgrind); `prim_indices` is read only for the face
    /// number of a hit. 12 bytes per triangle. Empty for other trees, and for a mesh of more
    /// vertices than the offsets can address ([`MAX_TREE_VERTICES`]), whose queries then search
    /// the triangles in order.
    pub(crate) leaf_tri_offsets: Vec<[u32; 3]>,
    /// One more than the largest vertex index the tree's triangles name, and `usize::MAX` for a
    /// tree without offsets (a generic tree, or a mesh with too many vertices for them): the
    /// mesh queries read vertices unchecked once the mesh is known to have this many, and
    /// search the mesh in order when it cannot have.
    pub(crate) vertex_bound: usize,
}

impl Bvh {
    /// The inner node `child` refers to, read without a bounds check: the traversals read one
    /// per node visited, and the check cost three instructions each time and a register in
    /// the loop. Under callgrind, without it: the height field's shadow rays 2.6% fewer
    /// instructions, the glass dragon's reflection rays 1.1% and its shadow rays 2.0%; the
    /// height field's primary rays the same (their loop spills another value instead).
    ///
    /// Every inner-node reference a tree holds is in bounds: the builder (`build`) makes the
    /// root of a tree with nodes inner node 0 and puts in lanes only the indices of nodes it
    /// has made, or 0 in unused lanes; the fields are crate-private and no code outside the
    /// builder writes them. `tests::check_structure`, which every built tree in the tests goes
    /// through, asserts it of the root and of every lane of every node, used or not.
    ///
    /// # Safety
    ///
    /// `child` must be an inner-node reference (`count == 0`) read from this tree: its root, when
    /// the tree holds a primitive (an empty tree's root refers to no node), or a lane of one of
    /// its nodes.
    #[inline(always)]
    #[allow(unsafe_code)]
    pub(crate) unsafe fn inner(&self, child: ChildRef) -> &WideNode {
        debug_assert!(!child.is_leaf() && (child.index as usize) < self.nodes.len());
        // SAFETY: in bounds by the caller's contract and the builder's invariant above.
        unsafe { self.nodes.get_unchecked(child.index as usize) }
    }
}

/// Bytes between consecutive vertices of a mesh's positions, the unit of
/// [`Bvh::leaf_tri_offsets`].
pub(crate) const VERTEX_STRIDE: usize = std::mem::size_of::<crate::math::Point3>();

/// Most vertices a mesh's tree can address by `u32` byte offsets (2^28 at 16 bytes a vertex, a
/// mesh of 4 GiB of positions); a larger mesh gets a tree without them, and its queries search
/// its triangles in order.
pub const MAX_TREE_VERTICES: usize = (u32::MAX as usize + 1) / VERTEX_STRIDE;

/// The leaf block of a mesh's tree where the mesh queries test a leaf four triangles at a time
/// (`TriangleRay::intersect4_kz`, on `Vec4` lanes): on a CPU without AVX2, and on other
/// architectures. One such test costs the same for one triangle as for four. Counting a leaf's
/// cost in such blocks (as Embree does for its four-triangle leaves), with leaves of at most one
/// block, makes the SAH keep leaves of three or four triangles where it used to split them into
/// pairs: the benchmark's 1,000,000-triangle height field went from 506,430 leaves and 268,997
/// nodes (38.4 bytes per triangle for nodes and face numbers) to 254,366 leaves and 119,799
/// nodes (19.3 bytes per triangle), and its traversal from 342M to 314M instructions under
/// callgrind (benches/results/2026-12-16-vm-bvh-vs-embree-2.md).
pub const MESH_LEAF_BLOCK_VEC4: u32 = 4;

/// The leaf block of a mesh's tree where the mesh queries run their AVX2 copy ([`simd`]), which
/// tests a leaf eight triangles at a time on 256-bit lanes (`TriangleRay::intersect8_kz`), for
/// about what the four-lane test costs. The height field's tree has half the leaves and nodes
/// (130,909 and 25,988), takes 42.7 bytes per triangle instead of 48.8 and builds a fifth
/// faster, and a ray visits about as many leaves as with four (a camera ray about one, the one
/// it hits); the glass dragon renders about 10% faster
/// (benches/results/2026-12-24-vm-instructions-leaf-width.md).
pub const MESH_LEAF_BLOCK_AVX2: u32 = 8;

/// The leaf block of the mesh trees built on this CPU: [`MESH_LEAF_BLOCK_AVX2`] where the mesh
/// queries run their AVX2 copy, [`MESH_LEAF_BLOCK_VEC4`] elsewhere. The shape of a tree changes
/// no query's answer (each is the least `(t, face)` of the triangles hit, whatever the tree;
/// see [`mesh`]), only its speed and its figures in `whitted info`.
pub fn mesh_leaf_block() -> u32 {
    #[cfg(target_arch = "x86_64")]
    if simd::has_avx2() {
        return MESH_LEAF_BLOCK_AVX2;
    }
    MESH_LEAF_BLOCK_VEC4
}

/// Numbers describing a built BVH, for `whitted info` and the benchmarks.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct BvhStats {
    /// Inner nodes.
    pub nodes: usize,
    /// Leaves.
    pub leaves: usize,
    /// Primitives in leaves.
    pub prims: usize,
    /// Primitives kept out of the tree (unbounded).
    pub unbounded: usize,
    /// Most primitives in one leaf.
    pub max_leaf_prims: usize,
    /// Longest path from the root to a leaf, in edges (a tree that is one leaf has depth 0).
    pub depth: u32,
    /// SAH cost of the tree, normalised by the root's surface area, in the model the builder
    /// used: Σ_inner SA(n)/SA(root)·C_trav + Σ_leaves SA(l)/SA(root)·⌈count/block⌉·C_isect,
    /// where `block` is 1, or [`mesh_leaf_block`] for a mesh's tree.
    pub sah_cost: f64,
    /// Bytes of node and index storage, including a mesh tree's leaf-ordered vertex index
    /// triples (primitives and the mesh's own buffers not counted).
    pub bytes: usize,
}

impl BvhStats {
    /// Adds the numbers of another tree (depth and leaf size take the maximum; SAH costs add,
    /// which is only meaningful as a total).
    pub fn accumulate(&mut self, o: &BvhStats) {
        self.nodes += o.nodes;
        self.leaves += o.leaves;
        self.prims += o.prims;
        self.unbounded += o.unbounded;
        self.max_leaf_prims = self.max_leaf_prims.max(o.max_leaf_prims);
        self.depth = self.depth.max(o.depth);
        self.sah_cost += o.sah_cost;
        self.bytes += o.bytes;
    }
}

impl Bvh {
    /// Builds the tree over primitives with the given boxes (primitive `i` has box `bounds[i]`).
    /// Large trees are built in parallel on the rayon pool.
    pub fn build(bounds: &[Aabb]) -> Bvh {
        build::build(bounds, 1)
    }

    /// Builds the tree of a mesh over its triangles' boxes and vertex index triples (triangle
    /// `i` has box `bounds[i]` and vertices `indices[i]`), with the SAH counting leaves in
    /// blocks of [`mesh_leaf_block`] triangles, for the mesh queries ([`Bvh::intersect_mesh`],
    /// [`Bvh::occluded_mesh`]), which need a tree built this way. The generic queries work on it
    /// too, with the same answers; only the tree's shape differs.
    pub fn build_mesh(bounds: &[Aabb], indices: &[[u32; 3]]) -> Bvh {
        Bvh::build_mesh_with_block(bounds, indices, mesh_leaf_block())
    }

    /// [`Bvh::build_mesh`] with leaves costed in blocks of `leaf_block` triangles (and of at
    /// most one block), for the tests of both copies of the queries on both shapes of tree.
    pub(crate) fn build_mesh_with_block(
        bounds: &[Aabb],
        indices: &[[u32; 3]],
        leaf_block: u32,
    ) -> Bvh {
        assert_eq!(bounds.len(), indices.len(), "one box per triangle");
        let mut bvh = build::build(bounds, leaf_block);
        bvh.set_leaf_vertices(indices);
        bvh
    }

    /// [`Bvh::build_mesh`] over the triangles of `mesh`, whose vertices are renumbered in the
    /// order the tree's leaves first name them ([`Mesh::renumber_vertices`]) before the tree
    /// takes their offsets, so that a leaf's vertices lie next to one another in memory. The
    /// triangles keep their numbers and their vertices. What `Geometry::build_accel` builds.
    pub fn build_mesh_in_leaf_order(bounds: &[Aabb], mesh: &mut Mesh) -> Bvh {
        assert_eq!(bounds.len(), mesh.indices.len(), "one box per triangle");
        let mut bvh = build::build(bounds, mesh_leaf_block());
        mesh.renumber_vertices(&bvh.prim_indices);
        bvh.set_leaf_vertices(&mesh.indices);
        bvh
    }

    /// Sets a mesh tree's vertex offsets (`Bvh::leaf_tri_offsets`) and bound from the mesh's
    /// index triples.
    fn set_leaf_vertices(&mut self, indices: &[[u32; 3]]) {
        let vertex_bound = indices
            .iter()
            .flatten()
            .max()
            .map_or(0, |&v| v as usize + 1);
        if vertex_bound > MAX_TREE_VERTICES {
            self.vertex_bound = usize::MAX;
            self.leaf_tri_offsets = Vec::new();
            return;
        }
        self.vertex_bound = vertex_bound;
        self.leaf_tri_offsets = self
            .prim_indices
            .iter()
            .map(|&face| indices[face as usize].map(|v| v * VERTEX_STRIDE as u32))
            .collect();
    }

    /// Counts and costs of the tree.
    pub fn stats(&self) -> BvhStats {
        let mut s = BvhStats {
            nodes: self.nodes.len(),
            unbounded: self.unbounded.len(),
            bytes: self.nodes.len() * std::mem::size_of::<WideNode>()
                + (self.prim_indices.len() + self.unbounded.len()) * 4
                + std::mem::size_of_val(self.leaf_tri_offsets.as_slice()),
            ..Default::default()
        };
        if self.prim_indices.is_empty() {
            return s;
        }
        let root_area = surface_area(&self.root_bounds).max(Float::MIN_POSITIVE) as f64;
        let mut stack = vec![(self.root, self.root_bounds, 0u32)];
        while let Some((c, b, depth)) = stack.pop() {
            let rel = surface_area(&b) as f64 / root_area;
            if c.is_leaf() {
                s.leaves += 1;
                s.prims += c.count as usize;
                s.max_leaf_prims = s.max_leaf_prims.max(c.count as usize);
                s.depth = s.depth.max(depth);
                let tests = c.count.div_ceil(self.leaf_block.max(1));
                s.sah_cost += rel * tests as f64 * SAH_INTERSECTION_COST as f64;
            } else {
                s.sah_cost += rel * SAH_TRAVERSAL_COST as f64;
                let node = &self.nodes[c.index as usize];
                for k in (0..BVH_WIDTH).filter(|&k| node.used(k)) {
                    stack.push((node.child[k], node.child_bounds(k), depth + 1));
                }
            }
        }
        s
    }

    /// The box of everything in the tree (unbounded primitives excluded).
    pub fn bounds(&self) -> Aabb {
        self.root_bounds
    }
}

/// Surface area of a box (0 for an empty one).
#[inline]
pub(crate) fn surface_area(b: &Aabb) -> Float {
    if b.is_empty() {
        return 0.0;
    }
    let d = b.max - b.min;
    2.0 * (d.x * d.y + d.y * d.z + d.z * d.x)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn unit_box_at(p: Vec3) -> Aabb {
        Aabb {
            min: p - Vec3::splat(0.5),
            max: p + Vec3::splat(0.5),
        }
    }

    /// Walks the tree checking that every primitive is reached exactly once and that each child
    /// box contains the boxes of the primitives below it.
    pub(super) fn check_structure(bvh: &Bvh, bounds: &[Aabb]) {
        let mut seen = vec![0u32; bounds.len()];
        for &i in &bvh.unbounded {
            seen[i as usize] += 1;
        }
        let mut stack = vec![(bvh.root, bvh.root_bounds, 0u32)];
        while let Some((c, b, depth)) = stack.pop() {
            assert!(depth <= MAX_DEPTH);
            if bvh.prim_indices.is_empty() {
                break;
            }
            if c.is_leaf() {
                assert!(c.count as usize <= MAX_LEAF_PRIMS || depth == 0);
                for &p in &bvh.prim_indices[c.index as usize..(c.index + c.count) as usize] {
                    seen[p as usize] += 1;
                    let pb = bounds[p as usize];
                    assert!(
                        b.min.cmple(pb.min).all() && b.max.cmpge(pb.max).all(),
                        "leaf box {b:?} does not contain primitive {p} {pb:?}"
                    );
                }
            } else {
                let node = &bvh.nodes[c.index as usize];
                // Every lane's reference, used or not, is in bounds (`Bvh::inner`'s contract).
                for k in 0..BVH_WIDTH {
                    let r = node.child[k];
                    assert!(
                        if r.is_leaf() {
                            (r.index + r.count) as usize <= bvh.prim_indices.len()
                        } else {
                            (r.index as usize) < bvh.nodes.len()
                        },
                        "lane {k} of node {} refers out of the tree: {r:?}",
                        c.index
                    );
                }
                let n_used = (0..BVH_WIDTH).filter(|&k| node.used(k)).count();
                assert!(n_used >= 2, "an inner node with {n_used} children");
                for k in (0..BVH_WIDTH).filter(|&k| node.used(k)) {
                    let cb = node.child_bounds(k);
                    assert!(b.min.cmple(cb.min).all() && b.max.cmpge(cb.max).all());
                    stack.push((node.child[k], cb, depth + 1));
                }
            }
        }
        assert!(seen.iter().all(|&n| n == 1), "primitives seen {seen:?}");
    }

    #[test]
    fn nodes_are_whole_cache_lines() {
        assert_eq!(std::mem::size_of::<Node>(), 64);
        assert_eq!(std::mem::size_of::<WideNode>(), 32 * BVH_WIDTH);
        assert_eq!(std::mem::size_of::<WideNode>() % 64, 0);
        assert_eq!(std::mem::align_of::<WideNode>(), 64);
    }

    #[test]
    fn every_primitive_is_in_exactly_one_leaf_inside_its_boxes() {
        // A 20×20×20 grid jittered deterministically, plus unbounded and empty boxes.
        let mut bounds = Vec::new();
        let mut state = 12345u32;
        let mut rnd = || {
            state = state.wrapping_mul(1664525).wrapping_add(1013904223);
            (state >> 8) as Float / (1 << 24) as Float
        };
        for i in 0..8000 {
            let p = Vec3::new(
                (i % 20) as Float,
                ((i / 20) % 20) as Float,
                (i / 400) as Float,
            );
            let b = unit_box_at(p + Vec3::new(rnd(), rnd(), rnd()));
            bounds.push(Aabb {
                min: b.min,
                max: b.max + Vec3::splat(3.0 * rnd()),
            });
        }
        bounds.push(Aabb::INFINITE);
        bounds.push(Aabb::EMPTY);
        let bvh = Bvh::build(&bounds);
        check_structure(&bvh, &bounds);
        let s = bvh.stats();
        assert_eq!(s.prims + s.unbounded, bounds.len());
        assert_eq!(s.unbounded, 2);
        // A tree whose inner nodes have 2 to BVH_WIDTH children: between (L − 1)/(BVH_WIDTH − 1)
        // and L − 1 of them.
        assert!(
            (BVH_WIDTH - 1) * s.nodes + 1 >= s.leaves && s.nodes < s.leaves,
            "{s:?}"
        );
        // Collapsing fills nodes: on average more than half their lanes hold a child (there are
        // N + L − 1 children in all).
        assert!(2 * (s.nodes + s.leaves - 1) > BVH_WIDTH * s.nodes, "{s:?}");
        // Balanced-ish: far below the SAH depth limit for a uniform grid.
        assert!(s.depth < 30, "depth {}", s.depth);
    }

    #[test]
    fn a_mesh_tree_keeps_leaves_of_one_full_block() {
        // The triangles of a 100×100 grid (as boxes): with leaves costed in blocks of four, the
        // SAH keeps almost every leaf at four triangles; the generic tree splits them smaller.
        let mut bounds = Vec::new();
        for j in 0..100 {
            for i in 0..100 {
                for k in 0..2 {
                    let p = Vec3::new(i as Float, 0.3 * k as Float, j as Float);
                    bounds.push(Aabb {
                        min: p,
                        max: p + Vec3::new(1.0, 0.1, 1.0),
                    });
                }
            }
        }
        // Any triples will do for the tree's shape; these say which face each one belongs to.
        let indices: Vec<[u32; 3]> = (0..bounds.len() as u32)
            .map(|i| [i, i + 1, i + 2])
            .collect();
        let mesh = Bvh::build_mesh(&bounds, &indices);
        check_structure(&mesh, &bounds);
        for (tri, &face) in mesh.leaf_tri_offsets.iter().zip(&mesh.prim_indices) {
            assert_eq!(*tri, indices[face as usize].map(|v| 16 * v));
        }
        assert_eq!(mesh.leaf_tri_offsets.len(), bounds.len());
        let (m, g) = (mesh.stats(), Bvh::build(&bounds).stats());
        assert_eq!(m.max_leaf_prims, mesh_leaf_block() as usize);
        // Leaves average more than 3.5 triangles, where the generic tree's average below 3.
        assert!(2 * m.prims > 7 * m.leaves, "{m:?}");
        assert!(g.prims < 3 * g.leaves, "{g:?}");
        // Fewer nodes, and fewer bytes for nodes and face numbers (the mesh tree also holds its
        // leaf-ordered vertex offsets, 12 bytes per triangle, which the generic tree has
        // no use for).
        let triples = std::mem::size_of_val(mesh.leaf_tri_offsets.as_slice());
        assert!(
            m.nodes < g.nodes && m.bytes - triples < g.bytes,
            "{m:?} {g:?}"
        );
    }

    #[test]
    fn coincident_boxes_are_split_at_the_median() {
        // Centroids that cannot be binned must still give leaves of at most MAX_LEAF_PRIMS.
        let bounds = vec![unit_box_at(Vec3::ZERO); 1000];
        let bvh = Bvh::build(&bounds);
        check_structure(&bvh, &bounds);
        let s = bvh.stats();
        assert!(s.max_leaf_prims <= MAX_LEAF_PRIMS);
        assert!(s.depth <= 8, "depth {}", s.depth);
    }

    #[test]
    fn past_the_sah_depth_median_splits_bound_the_depth() {
        // Each box 16 times as far out as the last: every other centroid falls in the first bin,
        // so the SAH peels one primitive off per level and the tree is as deep as the primitive
        // count allows. Below the SAH depth, median splits must take over and halve the rest.
        let bounds: Vec<Aabb> = (0..60)
            .map(|i| {
                let x = (16.0 as Float).powi(i - 30);
                Aabb {
                    min: Vec3::new(x, 0.0, 0.0),
                    max: Vec3::new(x * 1.01, 1.0, 1.0),
                }
            })
            .collect();
        let deep = Bvh::build(&bounds);
        check_structure(&deep, &bounds);
        // About 52 peeling levels of the binary tree (a leaf and an inner child each), of which
        // a wide node folds BVH_WIDTH − 1 into one: its lanes hold that many leaves and one
        // inner child.
        let deep_depth = deep.stats().depth as usize;
        assert!(deep_depth * (BVH_WIDTH - 1) >= 45, "depth {deep_depth}");
        let limited = build::build_with_sah_depth(&bounds, 8, 1);
        check_structure(&limited, &bounds);
        // 8 SAH levels peel 8 primitives, which fold into ⌈8 / (BVH_WIDTH − 1)⌉ wide levels; 52
        // remain, and halving them down to leaves of at most MAX_LEAF_PRIMS takes
        // ⌈log2(52 / 8)⌉ = 3 more binary levels, at most 3 wide ones.
        let limited_depth = limited.stats().depth as usize;
        assert!(
            limited_depth <= 8usize.div_ceil(BVH_WIDTH - 1) + 3 && limited_depth < deep_depth,
            "depth {limited_depth}"
        );
        assert!(limited.stats().max_leaf_prims <= MAX_LEAF_PRIMS);
    }

    #[test]
    fn sah_cost_of_two_far_apart_boxes() {
        // Two unit cubes 10 apart: the root node (cost C_trav · 1) plus two leaves, each of area
        // 6 against the root's 2(11·1 + 1·1 + 1·11) = 46.
        let bounds = [
            unit_box_at(Vec3::ZERO),
            unit_box_at(Vec3::new(10.0, 0.0, 0.0)),
        ];
        let s = Bvh::build(&bounds).stats();
        assert_eq!((s.nodes, s.leaves, s.depth), (1, 2, 1));
        let expected = SAH_TRAVERSAL_COST as f64 + 2.0 * 6.0 / 46.0 * SAH_INTERSECTION_COST as f64;
        assert!(
            (s.sah_cost - expected).abs() < 1e-6,
            "{} vs {expected}",
            s.sah_cost
        );
    }

    #[test]
    fn parallel_and_sequential_builds_agree() {
        // Above the parallel threshold the build runs as rayon tasks; the tree must not depend
        // on how the tasks were scheduled.
        let bounds: Vec<Aabb> = (0..20000)
            .map(|i| {
                let f = i as Float;
                unit_box_at(Vec3::new(
                    (f * 0.618).fract() * 100.0,
                    (f * 0.414).fract() * 100.0,
                    (f * 0.732).fract() * 100.0,
                ))
            })
            .collect();
        let a = Bvh::build(&bounds);
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(1)
            .build()
            .unwrap();
        let b = pool.install(|| Bvh::build(&bounds));
        assert_eq!(a.nodes, b.nodes);
        assert_eq!(a.prim_indices, b.prim_indices);
    }
}
