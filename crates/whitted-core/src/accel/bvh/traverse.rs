//! Closest-hit and any-hit traversal.
//!
//! Both queries walk the tree with a fixed-size stack (no allocation per ray). At an inner node
//! the ray is tested against all its children's boxes at once; the closest-hit query descends
//! into the nearest child hit and pushes the others with their entry distances, dropping any
//! unvisited whose entry lies beyond a hit found by the time it is popped.
//!
//! The box test is the slab test with the exit distance enlarged by 1 + 2γ(3), which makes it
//! conservative under rounding (pbrt-v4 §6.8.2): a primitive the ray hits is never culled because
//! its box test rounded the wrong way. The factor is folded into the reciprocal direction the
//! exits are computed with, once per ray, rather than multiplied into every exit: the exit
//! `(far − o)·(inv·s)` goes through the same four roundings as pbrt's `((far − o)·inv)·s` (the
//! reciprocal, the difference, two products), so the same bound covers it. A zero direction
//! component gives an infinite reciprocal; a 0·∞ NaN (origin exactly on a slab plane) is ignored
//! by the running `min`/`max`, which counts the ray as inside that slab, again the conservative
//! answer.

use super::{Bvh, ChildRef, WideNode, BVH_WIDTH};
use crate::accel::Aabb;
use crate::math::{gamma, Float, Vec3};
use crate::ray::Ray;
use glam::Vec4;
use std::mem::MaybeUninit;

/// Entries of the traversal stack, all on the machine stack: the power of two above the most a
/// traversal can hold ([`super::MAX_STACK_ENTRIES`]), which lets every index be masked into the
/// array instead of checked. (The array is left
/// uninitialised, `[const { MaybeUninit::uninit() }; _]`: zeroing it for every ray took vector
/// stores, or a `memset` call, and an uninitialised array costs only the pages it reaches,
/// which for the few entries a ray uses are the ones around the stack pointer.)
///
/// A stack of 32 entries that spilled to a heap vector beyond them had cost more: it kept two
/// counts, its own and the vector's, which the traversal loops stored to memory on every node,
/// and the spill's out-of-line path left too few registers for the AVX2 box test's plane
/// offsets, which the any-hit loop reloaded on every node. Without it the height field's shadow
/// rays take 6.0% fewer instructions under callgrind (950 to 893 a ray), its primary rays 2.7%
/// (818 to 796), and the primary rays ran 4% faster (median of five alternating runs of
/// `bvh_bench --threads 1 --repeat 5`: 7.79 to 8.12 Mrays/s; shadow rays 6.84 to 6.88).
const STACK_ENTRIES: usize = 1024;
const _: () = assert!(STACK_ENTRIES.is_power_of_two());
const _: () = assert!(STACK_ENTRIES >= super::MAX_STACK_ENTRIES);

/// A LIFO stack of [`STACK_ENTRIES`] entries in place: no traversal of a tree this crate builds
/// can fill it. Were one to (a tree deeper than [`super::MAX_DEPTH`]), the masked indices would
/// wrap around and overwrite the oldest entries, which would lose subtrees but never touch
/// memory outside the array.
struct TraversalStack<T: Copy> {
    /// `entries[..n]` are initialised: `push` writes an entry before it counts it.
    entries: [MaybeUninit<T>; STACK_ENTRIES],
    n: usize,
}

impl<T: Copy> TraversalStack<T> {
    const MASK: usize = STACK_ENTRIES - 1;

    #[inline(always)]
    fn new() -> Self {
        TraversalStack {
            entries: [const { MaybeUninit::uninit() }; STACK_ENTRIES],
            n: 0,
        }
    }

    #[inline(always)]
    fn push(&mut self, v: T) {
        debug_assert!(self.n < STACK_ENTRIES);
        self.entries[self.n & Self::MASK] = MaybeUninit::new(v);
        self.n += 1;
    }

    /// Entry `i`, which must be below `n`.
    #[inline(always)]
    #[allow(unsafe_code)]
    fn get(&self, i: usize) -> T {
        debug_assert!(i < self.n);
        // SAFETY: the entries below `n` are initialised (see `entries`), and every caller
        // reads one of them; masked, `i` is in bounds whatever it is (the mask's wrap-around,
        // were the stack ever to overflow, reads an entry written earlier, so initialised).
        unsafe { self.entries[i & Self::MASK].assume_init() }
    }

    #[inline(always)]
    fn pop(&mut self) -> Option<T> {
        if self.n == 0 {
            return None;
        }
        let v = self.get(self.n - 1);
        self.n -= 1;
        Some(v)
    }
}

impl TraversalStack<(ChildRef, Float)> {
    /// Pushes `entry`, then moves it down past the entries above `base` that are nearer (entered
    /// at a smaller distance), so that those pushed since `base` stay sorted with the nearest on
    /// top: insertion sort on the stack itself.
    #[inline(always)]
    fn push_by_entry(&mut self, base: usize, entry: (ChildRef, Float)) {
        debug_assert!(base <= self.n && self.n < STACK_ENTRIES);
        let mut k = self.n;
        // `k − 1 < n` wherever `get` reads.
        while k > base && self.get(k - 1).1 < entry.1 {
            self.entries[k & Self::MASK] = MaybeUninit::new(self.get(k - 1));
            k -= 1;
        }
        self.entries[k & Self::MASK] = MaybeUninit::new(entry);
        self.n += 1;
    }
}

/// What [`Bvh::traverse_closest`] does at a leaf: test the primitives `prim_indices[range]` and
/// lower `t_max` to any closer hit. A trait rather than a closure so that an implementation can
/// force its test inline (a closure is inlined or not as the compiler sees fit; the mesh queries'
/// AVX2 copy needs theirs inlined to compile it with AVX2). Closures implement it too.
pub(super) trait LeafClosest {
    fn test(&mut self, range: std::ops::Range<usize>, t_max: &mut Float);
}

impl<F: FnMut(std::ops::Range<usize>, &mut Float)> LeafClosest for F {
    #[inline(always)]
    fn test(&mut self, range: std::ops::Range<usize>, t_max: &mut Float) {
        self(range, t_max)
    }
}

/// What [`Bvh::traverse_any`] does at a leaf: whether one of `prim_indices[range]` blocks.
pub(super) trait LeafAny {
    fn test(&mut self, range: std::ops::Range<usize>) -> bool;
}

impl<F: FnMut(std::ops::Range<usize>) -> bool> LeafAny for F {
    #[inline(always)]
    fn test(&mut self, range: std::ops::Range<usize>) -> bool {
        self(range)
    }
}

/// What the box test needs of a ray, computed once per query ([`Bvh::enter`]).
pub(super) struct RayBoxes {
    pub(super) origin: [Float; 3],
    pub(super) inv_dir: [Float; 3],
    /// Per axis, whether the ray runs towards −axis (it then enters through the upper plane).
    neg: [usize; 3],
    /// `inv_dir` times [`exit_scale`], for the exit distances.
    pub(super) inv_dir_far: [Float; 3],
    /// Per axis, the byte offsets into a node's `planes` of the near and the far plane (the
    /// planes `axis + 3·neg` and `axis + 3 − 3·neg`), for the AVX2 box test, which reads the
    /// planes at these offsets: computed once per query instead of once for the root's test
    /// and again for the traversal's. Private, so that only [`RayBoxes::new`] sets them (the
    /// AVX2 test's reads rely on their being within `planes`).
    plane_bytes: [[usize; 2]; 3],
}

/// The box test of one node: a trait so that the mesh queries' AVX2 copy can put its own, on
/// 256-bit vectors, in the traversal ([`super::simd`]), in place of the baseline one
/// ([`Vec4Boxes`]); their answers are bit for bit the same. Each test makes what it needs of a
/// ray beyond its [`RayBoxes`] (its splats) in [`BoxTest::prepare`], once per query.
pub(super) trait BoxTest {
    /// What the test needs of a ray beyond its [`RayBoxes`], made once per query.
    type Prepared;
    fn prepare(rb: &RayBoxes) -> Self::Prepared;
    /// Entry distances of the ray into the node's lanes and the bit mask of the lanes hit (bit
    /// `k` for lane `k`) within `(0, t_max)`; the entries of lanes not hit are meaningless.
    /// `t_max` is finite or NaN, as [`box_bound`] makes it: no lane whose entry is infinite
    /// can then pass.
    fn children(
        rb: &RayBoxes,
        prepared: &Self::Prepared,
        node: &WideNode,
        t_max: Float,
    ) -> ([Float; BVH_WIDTH], u32);
}

/// The box test on `Vec4` lanes, four at a time: on the SSE2 every x86-64 has (and portable
/// code elsewhere).
pub(super) struct Vec4Boxes;

/// What [`Vec4Boxes`] prepares of a ray: its `origin`, `inv_dir` and `inv_dir_far` per axis,
/// splat over four lanes.
pub(super) struct Vec4Splats {
    origin: [Vec4; 3],
    inv_dir: [Vec4; 3],
    inv_dir_far: [Vec4; 3],
}

impl BoxTest for Vec4Boxes {
    type Prepared = Vec4Splats;

    #[inline(always)]
    fn prepare(rb: &RayBoxes) -> Vec4Splats {
        Vec4Splats {
            origin: rb.origin.map(Vec4::splat),
            inv_dir: rb.inv_dir.map(Vec4::splat),
            inv_dir_far: rb.inv_dir_far.map(Vec4::splat),
        }
    }

    /// Entry distances of the ray into the node's lanes and the bit mask of the lanes hit (bit
    /// `k` for lane `k`), from one `movmskps` per four lanes, so that the traversal visits only
    /// the lanes hit instead of branching on each; the entries of lanes not hit are
    /// meaningless. A lane is hit when its entry is at most its exit, which is at most the
    /// finite `t_max` ([`box_bound`]): an infinite entry (from a ray parallel to a slab it lies
    /// outside of) never is, and nor are unused lanes, whose inverted boxes give an exit of −∞. `t.max(acc)` is `maxps`, which returns `t`
    /// only if `t > acc`, exactly [`max_keep`]`(acc, t)` (and `min` likewise [`min_keep`]), so
    /// the lanes are bit for bit the scalar slab test ([`RayBoxes::single`]). (Loops over plain
    /// arrays, left to the compiler to vectorise, came out as a jumble of scalar and vector
    /// code.)
    #[inline(always)]
    fn children(
        rb: &RayBoxes,
        splats: &Vec4Splats,
        node: &WideNode,
        t_max: Float,
    ) -> ([Float; BVH_WIDTH], u32) {
        const QUADS: usize = BVH_WIDTH / 4;
        let mut entry = [Vec4::ZERO; QUADS];
        let mut exit = [Vec4::splat(t_max); QUADS];
        for axis in 0..3 {
            // The near plane is the upper one for a ray running towards −axis. `& 1` lets the
            // compiler see both indices are below 6, so no bounds checks remain.
            let neg = rb.neg[axis] & 1;
            let near = &node.planes[axis + 3 * neg];
            let far = &node.planes[axis + 3 - 3 * neg];
            let (o, inv, inv_far) = (
                splats.origin[axis],
                splats.inv_dir[axis],
                splats.inv_dir_far[axis],
            );
            for q in 0..QUADS {
                let t_near = (Vec4::from_slice(&near[4 * q..4 * q + 4]) - o) * inv;
                let t_far = (Vec4::from_slice(&far[4 * q..4 * q + 4]) - o) * inv_far;
                entry[q] = t_near.max(entry[q]);
                exit[q] = t_far.min(exit[q]);
            }
        }
        let mut hit = 0;
        let mut entries = [0.0; BVH_WIDTH];
        for q in 0..QUADS {
            let lanes = entry[q].cmple(exit[q]);
            hit |= lanes.bitmask() << (4 * q);
            entry[q].write_to_slice(&mut entries[4 * q..4 * q + 4]);
        }
        (entries, hit)
    }
}

/// Factor by which the closest-hit traversal enlarges the closest hit so far before it culls
/// subtrees against it. Ties between equally close hits are broken by face number (the mesh
/// queries' rule, [`crate::shape::mesh::closer`]), so a subtree whose box the ray enters at the
/// closest hit's distance may still hold the winner: a ray through a vertex shared by
/// triangles in two leaves hits them all at the same `t`, but the computed entry into a box
/// with that vertex on its face can round to just beyond that `t`. Culling only beyond a
/// relative margin far above those roundings (a few units in the last place of either
/// distance) visits such boxes; it costs the subtrees entered in the sliver behind the hit.
pub(super) const CULL_MARGIN: Float = 1.0 + 1.0 / 4096.0;

/// The bound the box tests take for a query bound `t`: `t` with an infinity lowered to the
/// largest finite float, a NaN kept. Against a finite bound, a lane whose entry is infinite (a
/// ray parallel to a slab it lies outside of) fails `entry ≤ exit` by itself, so the tests
/// need no second comparison to drop it: against an infinite bound they had one, `entry ≠ ∞`
/// (three instructions per node). Every lane with a finite entry passes against the lowered
/// bound exactly when it passed against `∞`: its exit is the lesser of the bound and its far
/// distances, and at least its entry either way. Done once per query and per leaf reached,
/// not per node.
#[inline(always)]
pub(super) fn box_bound(t: Float) -> Float {
    min_keep(t, Float::MAX)
}

/// Factor by which slab exit distances are enlarged to absorb rounding.
#[inline]
pub(super) fn exit_scale() -> Float {
    1.0 + 2.0 * gamma(3)
}

/// `max(acc, t)`, keeping `acc` when `t` is NaN. Written as a comparison rather than
/// `f32::max`, whose NaN handling costs extra instructions, so that it compiles to one `maxss`.
#[inline(always)]
fn max_keep(acc: Float, t: Float) -> Float {
    if t > acc {
        t
    } else {
        acc
    }
}

/// `min(acc, t)`, keeping `acc` when `t` is NaN.
#[inline(always)]
fn min_keep(acc: Float, t: Float) -> Float {
    if t < acc {
        t
    } else {
        acc
    }
}

/// `RayBoxes::plane_bytes` for each combination of sign bits (bit `axis` set for a ray running
/// towards −axis).
const SIGN_PLANE_BYTES: [[[usize; 2]; 3]; 8] = {
    const PLANE: usize = std::mem::size_of::<[Float; BVH_WIDTH]>();
    let mut t = [[[0; 2]; 3]; 8];
    let mut signs = 0;
    while signs < 8 {
        let mut axis = 0;
        while axis < 3 {
            let neg = (signs >> axis) & 1;
            t[signs][axis] = [PLANE * (axis + 3 * neg), PLANE * (axis + 3 - 3 * neg)];
            axis += 1;
        }
        signs += 1;
    }
    t
};

impl RayBoxes {
    #[inline]
    pub(super) fn new(ray: &Ray) -> RayBoxes {
        let inv = Vec3::ONE / ray.dir;
        let inv_dir = inv.to_array();
        // The three sign bits at once (one `movmskps`), and the plane offsets looked up by
        // them: computed axis by axis from each component's sign they took 24 instructions per
        // query.
        let signs = (inv.is_negative_bitmask() & 7) as usize;
        let neg = [signs & 1, (signs >> 1) & 1, (signs >> 2) & 1];
        let origin = ray.origin.to_array();
        let inv_dir_far = inv_dir.map(|inv| inv * exit_scale());
        RayBoxes {
            plane_bytes: SIGN_PLANE_BYTES[signs],
            origin,
            inv_dir,
            neg,
            inv_dir_far,
        }
    }

    /// The byte offsets into a node's `planes` of the ray's near and far plane on `axis`
    /// (below 3): each is that of one of the six planes.
    #[inline(always)]
    pub(super) fn plane_bytes(&self, axis: usize) -> [usize; 2] {
        self.plane_bytes[axis]
    }

    /// Entry distance into one box, `INFINITY` for a miss.
    #[inline]
    fn single(&self, b: &Aabb, t_max: Float) -> Float {
        let (mut entry, mut exit) = (0.0 as Float, t_max);
        for axis in 0..3 {
            let (near, far) = if self.neg[axis] == 1 {
                (b.max[axis], b.min[axis])
            } else {
                (b.min[axis], b.max[axis])
            };
            entry = max_keep(entry, (near - self.origin[axis]) * self.inv_dir[axis]);
            exit = min_keep(exit, (far - self.origin[axis]) * self.inv_dir_far[axis]);
        }
        if entry <= exit {
            entry
        } else {
            Float::INFINITY
        }
    }
}

impl Bvh {
    /// The closest hit in `(0, ray.t_max)`. `hit_prim(prim_idx, ray, t_max)` intersects one
    /// primitive and returns its hit parameter and payload if it lies in `(0, t_max)`; it is
    /// called with a `t_max` that shrinks to the closest hit found so far.
    #[inline]
    pub fn intersect<H>(
        &self,
        ray: &Ray,
        mut hit_prim: impl FnMut(u32, &Ray, Float) -> Option<(Float, H)>,
    ) -> Option<(Float, H)> {
        let mut closest = None;
        let mut t_max = ray.t_max;
        for &prim_idx in &self.unbounded {
            if let Some((t, h)) = hit_prim(prim_idx, ray, t_max) {
                t_max = t;
                closest = Some((t, h));
            }
        }
        let Some(entered) = self.enter::<Vec4Boxes>(ray, t_max * CULL_MARGIN) else {
            return closest;
        };
        self.traverse_closest::<Vec4Boxes>(
            &entered,
            t_max,
            &mut |leaf: std::ops::Range<usize>, t_max: &mut Float| {
                for &prim_idx in &self.prim_indices[leaf] {
                    if let Some((t, h)) = hit_prim(prim_idx, ray, *t_max) {
                        *t_max = t;
                        closest = Some((t, h));
                    }
                }
            },
        );
        closest
    }

    /// Whether any primitive blocks the ray in `(0, ray.t_max)`; stops at the first one found.
    /// `blocks(prim_idx, ray)` answers for one primitive.
    #[inline]
    pub fn occluded(&self, ray: &Ray, mut blocks: impl FnMut(u32, &Ray) -> bool) -> bool {
        if self.unbounded.iter().any(|&prim_idx| blocks(prim_idx, ray)) {
            return true;
        }
        let Some(entered) = self.enter::<Vec4Boxes>(ray, ray.t_max) else {
            return false;
        };
        self.traverse_any::<Vec4Boxes>(&entered, ray.t_max, |leaf: std::ops::Range<usize>| {
            self.prim_indices[leaf]
                .iter()
                .any(|&prim_idx| blocks(prim_idx, ray))
        })
    }

    /// What the traversal needs of `ray` if it reaches the tree within `(0, t_box)`, and `None`
    /// if the tree is empty or the ray misses it (then no primitive can be hit, the box test
    /// being conservative). When the root is an inner node, "reaches" means that the ray hits
    /// one of the root's children, whose box test is done here and handed to the traversal
    /// (one wide test instead of a scalar test of the root's box followed by the same wide
    /// test). Separate from [`Bvh::traverse_closest`] and [`Bvh::traverse_any`] so that a
    /// caller can leave its own per-query setup (the mesh queries' triangle shear) until the
    /// ray is known to reach the tree: a quarter of the benchmark's primary rays miss it.
    ///
    /// A ray with a NaN or infinite component in its origin or direction reaches nothing: its
    /// slab distances can be NaN on every axis, which the box test ignores, so that every lane
    /// would pass, the unused ones too, and the traversal would follow their child references,
    /// which lead back to the root (node 0), without end. (A root that is a leaf is only tested,
    /// which such a ray cannot harm.)
    #[inline(always)]
    #[allow(unsafe_code)] // Only `Bvh::inner`, on references read from the tree.
    pub(super) fn enter<B: BoxTest>(&self, ray: &Ray, t_box: Float) -> Option<Entered<B>> {
        if self.prim_indices.is_empty() {
            return None;
        }
        let t_box = box_bound(t_box);
        let rb = RayBoxes::new(ray);
        let prepared = B::prepare(&rb);
        let root_children = if self.root.is_leaf() {
            if rb.single(&self.root_bounds, t_box) == Float::INFINITY {
                return None;
            }
            ([0.0; BVH_WIDTH], 0)
        } else {
            // SAFETY: the root of a tree that holds a primitive, an inner node.
            let root = unsafe { self.inner(self.root) };
            let children = B::children(&rb, &prepared, root, t_box);
            // Checked only here, so that rays missing the tree do not pay for it. Finite
            // components are those of magnitude below infinity (NaN compares false).
            let finite =
                ray.origin.abs().cmplt(Vec3::INFINITY) & ray.dir.abs().cmplt(Vec3::INFINITY);
            if children.1 == 0 || !finite.all() {
                return None;
            }
            children
        };
        Some(Entered {
            rb,
            prepared,
            root_children,
        })
    }

    /// The next subtree on `stack` that the ray enters within `t_cull`, or `None` when the
    /// stack runs out.
    #[inline(always)]
    fn pop_within(
        stack: &mut TraversalStack<(ChildRef, Float)>,
        t_cull: Float,
    ) -> Option<ChildRef> {
        loop {
            let (child, t_entry) = stack.pop()?;
            if t_entry <= t_cull {
                return Some(child);
            }
        }
    }

    /// Front-to-back traversal of the tree (not the unbounded list) by a ray that reaches it
    /// (`entered` from [`Bvh::enter`] with `t_box = t_max·CULL_MARGIN`). `leaf(range, t_max)`
    /// tests the primitives `prim_indices[range]` and lowers `t_max` to any closer hit it
    /// finds.
    #[inline(always)]
    #[allow(unsafe_code)] // Only `Bvh::inner`, on references read from the tree.
    pub(super) fn traverse_closest<B: BoxTest>(
        &self,
        entered: &Entered<B>,
        mut t_max: Float,
        leaf: &mut impl LeafClosest,
    ) {
        let rb = &entered.rb;
        let root = self.root;
        if root.is_leaf() {
            let start = root.index as usize;
            leaf.test(start..start + root.count as usize, &mut t_max);
            return;
        }
        let mut stack = TraversalStack::<(ChildRef, Float)>::new();
        // Subtrees entered beyond this are culled (see `CULL_MARGIN`).
        let mut t_cull = box_bound(t_max * CULL_MARGIN);
        // The inner node visited and its children hit, the root's from `enter`.
        // SAFETY: the root of a tree the ray entered, so not empty; an inner node.
        let mut node = unsafe { self.inner(root) };
        let (mut entries, mut mask) = entered.root_children;
        loop {
            // Where to go from `node`: its nearest child hit, the others pushed.
            let next = if mask & mask.wrapping_sub(1) == 0 {
                if mask != 0 {
                    // One lane hit, the commonest case: descend without sorting.
                    Some(node.child[mask.trailing_zeros() as usize])
                } else {
                    Self::pop_within(&mut stack, t_cull)
                }
            } else if (mask & (mask - 1)) & ((mask & (mask - 1)) - 1) == 0 {
                // Two lanes hit, the next commonest: the order the sort below gives them (the
                // later lane goes first when their entries are equal), without it. (Two bits
                // tested by clearing the lowest twice: `count_ones` is no single instruction
                // on baseline x86-64, which has no `popcnt`.)
                let a = mask.trailing_zeros() as usize;
                let b = (mask & (mask - 1)).trailing_zeros() as usize;
                let (near, far) = if entries[a] < entries[b] {
                    (a, b)
                } else {
                    (b, a)
                };
                stack.push((node.child[far], entries[far]));
                Some(node.child[near])
            } else {
                // Three or more: the lanes hit are pushed in lane order, each moved down past
                // those nearer, so that they lie sorted with the farthest deepest; the
                // nearest, on top, is visited now. (Sorting in place, rather than in an array
                // of its own that was then copied to the stack, saved 1.9% of the height
                // field's primary-ray instructions and 1.5% of the glass dragon's reflection
                // rays', under callgrind.)
                let base = stack.n;
                while mask != 0 {
                    let lane = mask.trailing_zeros() as usize;
                    mask &= mask - 1;
                    stack.push_by_entry(base, (node.child[lane], entries[lane]));
                }
                stack.pop().map(|(nearest, _)| nearest)
            };
            let Some(mut child) = next else {
                return;
            };
            // Down to the next inner node, through any leaves on the way.
            loop {
                if child.is_leaf() {
                    let start = child.index as usize;
                    leaf.test(start..start + child.count as usize, &mut t_max);
                    t_cull = box_bound(t_max * CULL_MARGIN);
                    // Pop the next subtree that may still hold something closer.
                    let Some(popped) = Self::pop_within(&mut stack, t_cull) else {
                        return;
                    };
                    child = popped;
                } else {
                    // SAFETY: a lane of one of the tree's nodes, an inner node.
                    node = unsafe { self.inner(child) };
                    (entries, mask) = B::children(rb, &entered.prepared, node, t_cull);
                    break;
                }
            }
        }
    }

    /// Traversal that stops as soon as `leaf(range)` reports a blocker, by a ray that reaches
    /// the tree (`entered` from [`Bvh::enter`] with `t_box = t_max`).
    #[inline(always)]
    #[allow(unsafe_code)] // Only `Bvh::inner`, on references read from the tree.
    pub(super) fn traverse_any<B: BoxTest>(
        &self,
        entered: &Entered<B>,
        t_max: Float,
        mut leaf: impl LeafAny,
    ) -> bool {
        let rb = &entered.rb;
        let mut current = self.root;
        if current.is_leaf() {
            let start = current.index as usize;
            return leaf.test(start..start + current.count as usize);
        }
        let mut stack = TraversalStack::<ChildRef>::new();
        let t_box = box_bound(t_max);
        // SAFETY: the root of a tree the ray entered, so not empty; an inner node.
        let mut node = unsafe { self.inner(current) };
        let mut mask = entered.root_children.1;
        loop {
            if mask != 0 {
                // Push every lane hit but the last, in lane order, and visit the last.
                loop {
                    let lane = mask.trailing_zeros() as usize;
                    mask &= mask - 1;
                    if mask == 0 {
                        current = node.child[lane];
                        break;
                    }
                    stack.push(node.child[lane]);
                }
            } else {
                match stack.pop() {
                    Some(child) => current = child,
                    None => return false,
                }
            }
            // Down to the next inner node, through any leaves on the way.
            loop {
                if current.is_leaf() {
                    let start = current.index as usize;
                    if leaf.test(start..start + current.count as usize) {
                        return true;
                    }
                    match stack.pop() {
                        Some(child) => current = child,
                        None => return false,
                    }
                } else {
                    // SAFETY: a lane of one of the tree's nodes, an inner node.
                    node = unsafe { self.inner(current) };
                    mask = B::children(rb, &entered.prepared, node, t_box).1;
                    break;
                }
            }
        }
    }
}

/// A ray that reaches a tree ([`Bvh::enter`]).
pub(super) struct Entered<B: BoxTest> {
    rb: RayBoxes,
    prepared: B::Prepared,
    /// When the root is an inner node, the entries into its children and the mask of those
    /// hit (never empty).
    root_children: ([Float; BVH_WIDTH], u32),
}

/// A deterministic stream of numbers in [0, 1) for the box-test tests.
#[cfg(test)]
pub(super) fn test_random(seed: u32) -> impl FnMut() -> Float {
    let mut state = seed;
    move || {
        state = state.wrapping_mul(1664525).wrapping_add(1013904223);
        (state >> 8) as Float / (1 << 24) as Float
    }
}

/// Case `case` of the box-test tests: a node of two to [`BVH_WIDTH`] random boxes, and a ray
/// aimed near one of them (so that many lanes are hit) with, in some cases, a zero direction
/// component or an origin exactly on a slab plane (the 0·∞ cases); `None` for a zero direction.
#[cfg(test)]
pub(super) fn random_box_case(
    case: usize,
    rnd: &mut impl FnMut() -> Float,
) -> Option<(WideNode, RayBoxes, Float)> {
    let mut node = WideNode::EMPTY;
    let n_used = 2 + case % (BVH_WIDTH - 1);
    for c in 0..n_used {
        let lo = Vec3::new(rnd(), rnd(), rnd()) * 4.0 - 2.0;
        let size = Vec3::new(rnd(), rnd(), rnd()) * 2.0;
        let b = Aabb {
            min: lo,
            max: lo + size,
        };
        node.set_child(c, &b, ChildRef::default());
    }
    let aim = node.child_bounds(case % n_used);
    let target = aim.min + (aim.max - aim.min) * (Vec3::new(rnd(), rnd(), rnd()) * 1.4 - 0.2);
    let mut origin = Vec3::new(rnd(), rnd(), rnd()) * 8.0 - 4.0;
    let mut dir = target - origin;
    let axis = case % 3;
    match case % 5 {
        0 => dir[axis] = 0.0,
        1 => dir[axis] = -0.0,
        2 => {
            dir[axis] = 0.0;
            origin[axis] = node.planes[axis][0];
        }
        _ => {}
    }
    if dir == Vec3::ZERO {
        return None;
    }
    let t_max = if case % 2 == 0 {
        Float::INFINITY
    } else {
        3.0 * rnd()
    };
    Some((node, RayBoxes::new(&Ray::new(origin, dir)), t_max))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_wide_box_test_is_the_scalar_test_lane_by_lane() {
        // Random nodes and rays (`random_box_case`) against `single`.
        let mut rnd = test_random(987654321);
        let (mut n_hit, mut n_lanes) = (0, 0);
        for case in 0..20000 {
            let Some((node, rb, t_max)) = random_box_case(case, &mut rnd) else {
                continue;
            };
            let t_box = box_bound(t_max);
            let (entries, mask) = Vec4Boxes::children(&rb, &Vec4Boxes::prepare(&rb), &node, t_box);
            for (c, entry) in entries.iter().enumerate() {
                let expected = if node.used(c) {
                    rb.single(&node.child_bounds(c), t_max)
                } else {
                    Float::INFINITY
                };
                let hit = mask & (1 << c) != 0;
                assert_eq!(hit, expected != Float::INFINITY, "case {case} lane {c}");
                if hit {
                    assert_eq!(entry.to_bits(), expected.to_bits(), "case {case} lane {c}");
                    n_hit += 1;
                }
                n_lanes += node.used(c) as usize;
            }
        }
        // Both outcomes are common, so the comparison means something.
        assert!(
            n_hit * 10 > n_lanes && n_hit * 10 < 9 * n_lanes,
            "{n_hit} of {n_lanes}"
        );
    }

    #[test]
    fn the_sign_tables_give_each_axis_its_near_and_far_plane() {
        // Every combination of signs, zeros of both signs and infinities among them: the tables
        // looked up by the sign bits against the definition axis by axis.
        let values = [2.5, -0.75, 0.0, -0.0, Float::INFINITY, Float::NEG_INFINITY];
        const PLANE: usize = std::mem::size_of::<[Float; BVH_WIDTH]>();
        for &x in &values {
            for &y in &values {
                for &z in &values {
                    let ray = Ray::new(Vec3::ZERO, Vec3::new(x, y, z));
                    let rb = RayBoxes::new(&ray);
                    for axis in 0..3 {
                        let neg = rb.inv_dir[axis].is_sign_negative() as usize;
                        assert_eq!(rb.neg[axis], neg, "dir ({x}, {y}, {z}) axis {axis}");
                        let (near, far) = (axis + 3 * neg, axis + 3 - 3 * neg);
                        assert_eq!(rb.plane_bytes(axis), [PLANE * near, PLANE * far]);
                    }
                }
            }
        }
    }

    #[test]
    fn the_stack_is_lifo_to_its_capacity() {
        // Every entry the bound on a traversal allows, and then the rest of the array.
        let mut stack = TraversalStack::<u32>::new();
        for i in 0..STACK_ENTRIES as u32 {
            stack.push(i);
        }
        for i in (0..STACK_ENTRIES as u32).rev() {
            assert_eq!(stack.pop(), Some(i));
        }
        assert_eq!(stack.pop(), None);
        // Interleaved pushes and pops.
        stack.push(7);
        stack.push(1000);
        assert_eq!(stack.pop(), Some(1000));
        stack.push(1001);
        stack.push(1002);
        assert_eq!((stack.pop(), stack.pop()), (Some(1002), Some(1001)));
        assert_eq!((stack.pop(), stack.pop()), (Some(7), None));
    }

    #[test]
    fn sorted_pushes_come_off_nearest_first() {
        let mut next = test_random(7);
        let mut stack = TraversalStack::<(ChildRef, Float)>::new();
        let mut expected: Vec<Vec<u32>> = Vec::new();
        // Groups of one to eight entries, pushed by entry on top of what is there, up to as
        // many entries as the deepest tree's traversal can hold; ties in entry come off in
        // reverse push order.
        let mut id = 0;
        while stack.n + BVH_WIDTH <= super::super::MAX_STACK_ENTRIES {
            let n = 1 + (next() * 8.0) as usize;
            let base = stack.n;
            let mut group: Vec<(Float, u32)> = Vec::new();
            for _ in 0..n {
                // Coarse entries, so that ties occur.
                let t = (next() * 4.0).floor();
                let child = ChildRef {
                    index: id,
                    count: 0,
                };
                stack.push_by_entry(base, (child, t));
                group.push((t, id));
                id += 1;
            }
            // Nearest first; of equal entries the later pushed first.
            group.sort_by(|a, b| a.0.total_cmp(&b.0).then(b.1.cmp(&a.1)));
            expected.push(group.into_iter().map(|(_, id)| id).collect());
        }
        assert!(id > 600, "{id} entries");
        for group in expected.iter().rev() {
            for &id in group {
                assert_eq!(stack.pop().map(|(c, _)| c.index), Some(id));
            }
        }
        assert_eq!(stack.pop(), None);
    }
}
