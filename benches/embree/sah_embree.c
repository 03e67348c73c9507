/* The SAH cost of a tree built by Embree 3's SAH builder over the benchmark's triangles, under
 * whitted's cost model, so that the two builders' trees can be compared by the number whitted
 * reports for its own (`sah_cost` of bvh_bench, `whitted info`).
 *
 *   gcc -O3 -march=native sah_embree.c -lembree3 -lm -o sah_embree
 *   ./sah_embree DIR THREADS REPEAT [BLOCK]
 *
 * DIR/mesh.bin is the mesh bvh_bench writes. Embree does not expose the tree of a scene, so
 * this builds with rtcBuildBVH, the builder API over the same SAH builder, with whitted's
 * constraints: up to 8 children per node, leaves of at most one block of BLOCK triangles (4 by
 * default; whitted's trees have blocks of 8 where its mesh queries run on AVX2, as bvh_bench's
 * leaf_block says), a block size of BLOCK in the SAH, traversal and intersection costs of 1. It builds at
 * RTC_BUILD_QUALITY_MEDIUM (binned SAH, as whitted's builder) and at RTC_BUILD_QUALITY_HIGH with
 * a split callback that clips triangles (spatial splits, as Embree's high-quality scenes).
 *
 * The cost, as whitted's `Bvh::stats` computes it: the sum over inner nodes of their surface
 * area relative to the root's (one box test of all children per node visited), plus the sum
 * over leaves of their relative area times ⌈primitives / BLOCK⌉ (one BLOCK-wide triangle test
 * per block). Prints one line of key=value pairs: per quality the cost, the inner nodes, leaves,
 * triangle references (more than the triangles with spatial splits) and the best build time. */

#include <embree3/rtcore.h>
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

typedef struct RTCBuildArguments RTCBuildArguments;
typedef struct RTCBuildPrimitive RTCBuildPrimitive;
typedef struct RTCBounds RTCBounds;

enum { WIDTH = 8 };

/* Triangles per leaf block: the fourth argument, 4 by default. */
static unsigned BLOCK = 4;

typedef struct Node {
    int leaf;
    unsigned count;            /* children, or primitives of a leaf */
    struct Node *child[WIDTH]; /* inner nodes */
    RTCBounds bounds[WIDTH];   /* of the children */
} Node;

typedef struct {
    const float *pos;
    const uint32_t *idx;
} Mesh;

static double now(void) {
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec + ts.tv_nsec * 1e-9;
}

static void *create_node(RTCThreadLocalAllocator alloc, unsigned count, void *user) {
    (void)user;
    Node *n = rtcThreadLocalAlloc(alloc, sizeof(Node), 16);
    n->leaf = 0;
    n->count = count;
    return n;
}

static void set_children(void *node, void **children, unsigned count, void *user) {
    (void)user;
    for (unsigned i = 0; i < count; i++) ((Node *)node)->child[i] = children[i];
}

static void set_bounds(void *node, const RTCBounds **bounds, unsigned count, void *user) {
    (void)user;
    for (unsigned i = 0; i < count; i++) ((Node *)node)->bounds[i] = *bounds[i];
}

static void *create_leaf(RTCThreadLocalAllocator alloc, const RTCBuildPrimitive *prims,
                         size_t count, void *user) {
    (void)prims;
    (void)user;
    Node *n = rtcThreadLocalAlloc(alloc, sizeof(Node), 16);
    n->leaf = 1;
    n->count = (unsigned)count;
    return n;
}

/* The bounds of the part of triangle `prim` (already clipped to its box) on either side of the
 * plane `dim` = `pos`: the box of its vertices and edge crossings on each side, cut to the
 * primitive's box. */
static void split_triangle(const RTCBuildPrimitive *prim, unsigned dim, float pos,
                           RTCBounds *left, RTCBounds *right, void *user) {
    const Mesh *m = user;
    const uint32_t *t = m->idx + 3 * (size_t)prim->primID;
    float v[3][3];
    for (int k = 0; k < 3; k++) memcpy(v[k], m->pos + 3 * (size_t)t[k], sizeof v[k]);
    float lo[2][3], hi[2][3];
    for (int s = 0; s < 2; s++)
        for (int a = 0; a < 3; a++) lo[s][a] = INFINITY, hi[s][a] = -INFINITY;
#define ADD(s, p)                                   \
    for (int a = 0; a < 3; a++) {                   \
        lo[s][a] = fminf(lo[s][a], (p)[a]);         \
        hi[s][a] = fmaxf(hi[s][a], (p)[a]);         \
    }
    for (int k = 0; k < 3; k++) {
        const float *p = v[k], *q = v[(k + 1) % 3];
        if (p[dim] <= pos) ADD(0, p);
        if (p[dim] >= pos) ADD(1, p);
        if ((p[dim] < pos && q[dim] > pos) || (p[dim] > pos && q[dim] < pos)) {
            float f = (pos - p[dim]) / (q[dim] - p[dim]), x[3];
            for (int a = 0; a < 3; a++) x[a] = p[a] + f * (q[a] - p[a]);
            x[dim] = pos;
            ADD(0, x);
            ADD(1, x);
        }
    }
#undef ADD
    const float plo[3] = {prim->lower_x, prim->lower_y, prim->lower_z};
    const float phi[3] = {prim->upper_x, prim->upper_y, prim->upper_z};
    float out[2][6];
    for (int s = 0; s < 2; s++)
        for (int a = 0; a < 3; a++) {
            out[s][a] = fmaxf(lo[s][a], plo[a]);
            out[s][3 + a] = fminf(hi[s][a], phi[a]);
        }
    out[0][3 + dim] = fminf(out[0][3 + dim], pos);
    out[1][dim] = fmaxf(out[1][dim], pos);
    RTCBounds *b[2] = {left, right};
    for (int s = 0; s < 2; s++) {
        b[s]->lower_x = out[s][0], b[s]->lower_y = out[s][1], b[s]->lower_z = out[s][2];
        b[s]->upper_x = out[s][3], b[s]->upper_y = out[s][4], b[s]->upper_z = out[s][5];
    }
}

static double area(const RTCBounds *b) {
    double dx = b->upper_x - b->lower_x, dy = b->upper_y - b->lower_y,
           dz = b->upper_z - b->lower_z;
    return (dx < 0 || dy < 0 || dz < 0) ? 0 : 2 * (dx * dy + dy * dz + dz * dx);
}

typedef struct {
    double cost;
    long inner, leaves, refs;
} Stats;

static void walk(const Node *n, double rel_area, double root_area, Stats *s) {
    if (n->leaf) {
        s->leaves++;
        s->refs += n->count;
        s->cost += rel_area * ((n->count + BLOCK - 1) / BLOCK);
        return;
    }
    s->inner++;
    s->cost += rel_area;
    for (unsigned i = 0; i < n->count; i++)
        walk(n->child[i], area(&n->bounds[i]) / root_area, root_area, s);
}

static Stats build(enum RTCBuildQuality q, RTCDevice dev, const Mesh *m, uint32_t nt,
                   int repeat, double *best_s) {
    size_t capacity = q == RTC_BUILD_QUALITY_HIGH ? 2 * (size_t)nt : nt;
    RTCBuildPrimitive *prims = aligned_alloc(32, capacity * sizeof *prims);
    RTCBounds root = {INFINITY, INFINITY, INFINITY, 0, -INFINITY, -INFINITY, -INFINITY, 0};
    Stats s = {0};
    *best_s = INFINITY;
    for (int r = 0; r < repeat; r++) {
        for (uint32_t i = 0; i < nt; i++) {
            RTCBuildPrimitive *p = &prims[i];
            p->lower_x = p->lower_y = p->lower_z = INFINITY;
            p->upper_x = p->upper_y = p->upper_z = -INFINITY;
            for (int k = 0; k < 3; k++) {
                const float *v = m->pos + 3 * (size_t)m->idx[3 * (size_t)i + k];
                p->lower_x = fminf(p->lower_x, v[0]), p->upper_x = fmaxf(p->upper_x, v[0]);
                p->lower_y = fminf(p->lower_y, v[1]), p->upper_y = fmaxf(p->upper_y, v[1]);
                p->lower_z = fminf(p->lower_z, v[2]), p->upper_z = fmaxf(p->upper_z, v[2]);
            }
            p->geomID = 0;
            p->primID = i;
            root.lower_x = fminf(root.lower_x, p->lower_x);
            root.lower_y = fminf(root.lower_y, p->lower_y);
            root.lower_z = fminf(root.lower_z, p->lower_z);
            root.upper_x = fmaxf(root.upper_x, p->upper_x);
            root.upper_y = fmaxf(root.upper_y, p->upper_y);
            root.upper_z = fmaxf(root.upper_z, p->upper_z);
        }
        RTCBVH bvh = rtcNewBVH(dev);
        RTCBuildArguments a = rtcDefaultBuildArguments();
        a.byteSize = sizeof a;
        a.buildQuality = q;
        a.maxBranchingFactor = WIDTH;
        a.maxDepth = 64;
        a.sahBlockSize = BLOCK;
        a.minLeafSize = 1;
        a.maxLeafSize = BLOCK;
        a.traversalCost = 1.0f;
        a.intersectionCost = 1.0f;
        a.bvh = bvh;
        a.primitives = prims;
        a.primitiveCount = nt;
        a.primitiveArrayCapacity = capacity;
        a.createNode = create_node;
        a.setNodeChildren = set_children;
        a.setNodeBounds = set_bounds;
        a.createLeaf = create_leaf;
        a.splitPrimitive = q == RTC_BUILD_QUALITY_HIGH ? split_triangle : NULL;
        a.userPtr = (void *)m;
        double t = now();
        Node *tree = rtcBuildBVH(&a);
        t = now() - t;
        if (!tree) {
            fprintf(stderr, "error: rtcBuildBVH failed (%d)\n", rtcGetDeviceError(dev));
            exit(1);
        }
        if (t < *best_s) *best_s = t;
        memset(&s, 0, sizeof s);
        /* The root's own box test is counted, as whitted counts it: relative area 1. A root
         * that is a leaf (at most BLOCK triangles) costs its block tests. */
        walk(tree, 1.0, area(&root), &s);
        rtcReleaseBVH(bvh);
    }
    free(prims);
    return s;
}

int main(int argc, char **argv) {
    if (argc != 4 && argc != 5) {
        fprintf(stderr, "usage: %s DIR THREADS REPEAT [BLOCK]\n", argv[0]);
        return 2;
    }
    if (argc == 5) {
        int block = atoi(argv[4]);
        if (block < 1 || block > 64) {
            fprintf(stderr, "error: BLOCK must be 1 to 64, not %s\n", argv[4]);
            return 2;
        }
        BLOCK = (unsigned)block;
    }
    char path[4096];
    snprintf(path, sizeof path, "%s/mesh.bin", argv[1]);
    FILE *f = fopen(path, "rb");
    if (!f) {
        fprintf(stderr, "error: cannot open %s\n", path);
        return 1;
    }
    fseek(f, 0, SEEK_END);
    size_t size = (size_t)ftell(f);
    fseek(f, 0, SEEK_SET);
    uint8_t *mesh = malloc(size);
    if (!mesh || fread(mesh, 1, size, f) != size) {
        fprintf(stderr, "error: cannot read %s\n", path);
        return 1;
    }
    fclose(f);
    uint32_t nv, nt;
    memcpy(&nv, mesh, 4);
    memcpy(&nt, mesh + 4, 4);
    if (size != 8 + (size_t)nv * 12 + (size_t)nt * 12) {
        fprintf(stderr, "error: %s has %zu bytes, expected %zu\n", path, size,
                8 + (size_t)nv * 12 + (size_t)nt * 12);
        return 1;
    }
    Mesh m = {(const float *)(mesh + 8), (const uint32_t *)(mesh + 8 + (size_t)nv * 12)};
    char cfg[64];
    snprintf(cfg, sizeof cfg, "threads=%d", atoi(argv[2]));
    RTCDevice dev = rtcNewDevice(cfg);
    if (!dev) {
        fprintf(stderr, "error: rtcNewDevice failed (%d)\n", rtcGetDeviceError(NULL));
        return 1;
    }
    int repeat = atoi(argv[3]);
    printf("embree_sah threads=%s triangles=%u block=%u", argv[2], nt, BLOCK);
    const char *names[2] = {"medium", "high"};
    enum RTCBuildQuality qs[2] = {RTC_BUILD_QUALITY_MEDIUM, RTC_BUILD_QUALITY_HIGH};
    for (int k = 0; k < 2; k++) {
        double best_s;
        Stats s = build(qs[k], dev, &m, nt, repeat, &best_s);
        printf(" %s_sah_cost=%.2f %s_inner=%ld %s_leaves=%ld %s_refs=%ld %s_build_s=%.4f",
               names[k], s.cost, names[k], s.inner, names[k], s.leaves, names[k], s.refs,
               names[k], best_s);
    }
    printf("\n");
    rtcReleaseDevice(dev);
    free(mesh);
    return 0;
}
