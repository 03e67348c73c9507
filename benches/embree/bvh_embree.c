/* Embree 3's side of benches/bvh_vs_embree.sh: reads the mesh and the ray sets written by
 * whitted's `bvh_bench` example and traces exactly those rays, with the single-ray API
 * (rtcIntersect1 / rtcOccluded1) and with 16-ray packets (rtcIntersect16 / rtcOccluded16).
 *
 *   gcc -O3 -march=native -fopenmp bvh_embree.c -lembree3 -o bvh_embree
 *   ./bvh_embree DIR THREADS REPEAT
 *   ./bvh_embree --kinds DIR THREADS REPEAT
 *
 * The second form is the scene part of the benchmark: DIR holds a scene's triangles (mesh.bin)
 * and the rays whitted's integrator traced to render it, by kind (camera.bin, shadow.bin,
 * reflection.bin, refraction.bin, written by whitted-scene's `rays_by_kind` example). Each kind
 * is traced alone with the single-ray API, shadow rays with rtcOccluded1 and the others with
 * rtcIntersect1, in the default and in the robust high-quality scene.
 *
 * Prints one line of key=value pairs. Build times are for a scene of one triangle geometry at
 * RTC_BUILD_QUALITY_HIGH (Embree's SAH builder with spatial splits) and at the default
 * RTC_BUILD_QUALITY_MEDIUM; memory is what Embree allocates for the high-quality scene, counted
 * by the device memory monitor, per triangle, with the vertex and index buffers included.
 *
 * The rays are traced twice: in the high-quality scene as Embree builds it by default, and in a
 * second high-quality scene with RTC_SCENE_FLAG_ROBUST, Embree's watertight mode (the keys with
 * robust_), which is what whitted's triangle test always is. */

#include <embree3/rtcore.h>
#include <math.h>
#include <omp.h>
#include <stdatomic.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

/* Embree 3's C API names its records as structs. */
typedef struct RTCRay RTCRay;
typedef struct RTCRayHit RTCRayHit;
typedef struct RTCRay16 RTCRay16;
typedef struct RTCRayHit16 RTCRayHit16;
typedef struct RTCIntersectContext RTCIntersectContext;

static atomic_llong g_bytes;

static bool monitor(void *user, ssize_t bytes, bool post) {
    (void)user;
    (void)post;
    atomic_fetch_add(&g_bytes, (long long)bytes);
    return true;
}

static double now(void) {
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec + ts.tv_nsec * 1e-9;
}

/* CPU seconds of the whole process (all threads), steadier than wall time on a shared machine. */
static double cpu_now(void) {
    struct timespec ts;
    clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
    return ts.tv_sec + ts.tv_nsec * 1e-9;
}

static void *read_file(const char *dir, const char *name, size_t *size) {
    char path[4096];
    snprintf(path, sizeof path, "%s/%s", dir, name);
    FILE *f = fopen(path, "rb");
    if (!f) {
        fprintf(stderr, "error: cannot open %s\n", path);
        exit(1);
    }
    fseek(f, 0, SEEK_END);
    *size = (size_t)ftell(f);
    fseek(f, 0, SEEK_SET);
    void *data = malloc(*size);
    if (!data || fread(data, 1, *size, f) != *size) {
        fprintf(stderr, "error: cannot read %s\n", path);
        exit(1);
    }
    fclose(f);
    return data;
}

typedef struct {
    uint32_t n;
    const float *r; /* n × 7 floats: origin, direction, t_max */
} Rays;

static Rays read_rays(const char *dir, const char *name) {
    size_t size;
    uint8_t *data = read_file(dir, name, &size);
    Rays rays;
    memcpy(&rays.n, data, 4);
    if (size != 4 + (size_t)rays.n * 28) {
        fprintf(stderr, "error: %s/%s has %zu bytes, expected %zu\n", dir, name, size,
                4 + (size_t)rays.n * 28);
        exit(1);
    }
    rays.r = (const float *)(data + 4);
    return rays;
}

static RTCScene build(RTCDevice dev, const float *pos, uint32_t nv, const uint32_t *idx,
                      uint32_t nt, enum RTCBuildQuality q, enum RTCSceneFlags flags,
                      double *seconds) {
    RTCScene scene = rtcNewScene(dev);
    rtcSetSceneFlags(scene, flags);
    rtcSetSceneBuildQuality(scene, q);
    RTCGeometry g = rtcNewGeometry(dev, RTC_GEOMETRY_TYPE_TRIANGLE);
    rtcSetGeometryBuildQuality(g, q);
    float *vb = rtcSetNewGeometryBuffer(g, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3,
                                        3 * sizeof(float), nv);
    uint32_t *ib = rtcSetNewGeometryBuffer(g, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3,
                                           3 * sizeof(uint32_t), nt);
    memcpy(vb, pos, (size_t)nv * 12);
    memcpy(ib, idx, (size_t)nt * 12);
    rtcCommitGeometry(g);
    rtcAttachGeometry(scene, g);
    rtcReleaseGeometry(g);
    double t = now();
    rtcCommitScene(scene);
    *seconds = now() - t;
    return scene;
}

static void set_ray(RTCRay *ray, const float *r) {
    ray->org_x = r[0];
    ray->org_y = r[1];
    ray->org_z = r[2];
    ray->dir_x = r[3];
    ray->dir_y = r[4];
    ray->dir_z = r[5];
    ray->tnear = 0.0f;
    ray->tfar = r[6];
    ray->time = 0.0f;
    ray->mask = 0xffffffffu;
    ray->id = 0;
    ray->flags = 0;
}

static long long intersect1(RTCScene s, Rays rays) {
    long long hits = 0;
#pragma omp parallel for schedule(dynamic, 4096) reduction(+ : hits)
    for (long i = 0; i < (long)rays.n; i++) {
        RTCIntersectContext ctx;
        rtcInitIntersectContext(&ctx);
        RTCRayHit rh;
        set_ray(&rh.ray, rays.r + 7 * i);
        rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
        rtcIntersect1(s, &ctx, &rh);
        hits += rh.hit.geomID != RTC_INVALID_GEOMETRY_ID;
    }
    return hits;
}

static long long occluded1(RTCScene s, Rays rays) {
    long long n = 0;
#pragma omp parallel for schedule(dynamic, 4096) reduction(+ : n)
    for (long i = 0; i < (long)rays.n; i++) {
        RTCIntersectContext ctx;
        rtcInitIntersectContext(&ctx);
        RTCRay ray;
        set_ray(&ray, rays.r + 7 * i);
        rtcOccluded1(s, &ctx, &ray);
        n += ray.tfar < 0.0f;
    }
    return n;
}

static void fill16(RTCRay16 *p, int *valid, Rays rays, long base) {
    for (int k = 0; k < 16; k++) {
        long i = base + k;
        valid[k] = i < (long)rays.n ? -1 : 0;
        const float *r = rays.r + 7 * (i < (long)rays.n ? i : 0);
        p->org_x[k] = r[0];
        p->org_y[k] = r[1];
        p->org_z[k] = r[2];
        p->dir_x[k] = r[3];
        p->dir_y[k] = r[4];
        p->dir_z[k] = r[5];
        p->tnear[k] = 0.0f;
        p->tfar[k] = r[6];
        p->time[k] = 0.0f;
        p->mask[k] = 0xffffffffu;
        p->id[k] = 0;
        p->flags[k] = 0;
    }
}

static long long intersect16(RTCScene s, Rays rays, int coherent) {
    long long hits = 0;
    long n_packets = ((long)rays.n + 15) / 16;
#pragma omp parallel for schedule(dynamic, 256) reduction(+ : hits)
    for (long pk = 0; pk < n_packets; pk++) {
        RTCIntersectContext ctx;
        rtcInitIntersectContext(&ctx);
        if (coherent) ctx.flags = RTC_INTERSECT_CONTEXT_FLAG_COHERENT;
        RTCRayHit16 rh __attribute__((aligned(64)));
        int valid[16] __attribute__((aligned(64)));
        fill16(&rh.ray, valid, rays, pk * 16);
        for (int k = 0; k < 16; k++) rh.hit.geomID[k] = RTC_INVALID_GEOMETRY_ID;
        rtcIntersect16(valid, s, &ctx, &rh);
        for (int k = 0; k < 16; k++)
            hits += valid[k] && rh.hit.geomID[k] != RTC_INVALID_GEOMETRY_ID;
    }
    return hits;
}

static long long occluded16(RTCScene s, Rays rays) {
    long long n = 0;
    long n_packets = ((long)rays.n + 15) / 16;
#pragma omp parallel for schedule(dynamic, 256) reduction(+ : n)
    for (long pk = 0; pk < n_packets; pk++) {
        RTCIntersectContext ctx;
        rtcInitIntersectContext(&ctx);
        RTCRay16 r __attribute__((aligned(64)));
        int valid[16] __attribute__((aligned(64)));
        fill16(&r, valid, rays, pk * 16);
        rtcOccluded16(valid, s, &ctx, &r);
        for (int k = 0; k < 16; k++) n += valid[k] && r.tfar[k] < 0.0f;
    }
    return n;
}

typedef long long (*TraceFn)(RTCScene, Rays);

/* Best wall seconds of `repeat` runs; *cpu gets the best CPU seconds. */
static double best(int repeat, RTCScene s, Rays rays, TraceFn f, long long *count, double *cpu) {
    double b = INFINITY;
    *cpu = INFINITY;
    for (int i = 0; i < repeat; i++) {
        double t = now(), c = cpu_now();
        *count = f(s, rays);
        t = now() - t;
        c = cpu_now() - c;
        if (t < b) b = t;
        if (c < *cpu) *cpu = c;
    }
    return b;
}

static long long intersect16_coherent(RTCScene s, Rays r) { return intersect16(s, r, 1); }

static int kinds_main(RTCDevice dev, const char *dir, int threads, int repeat,
                      const float *pos, uint32_t nv, const uint32_t *idx, uint32_t nt);

int main(int argc, char **argv) {
    int kinds = argc == 5 && strcmp(argv[1], "--kinds") == 0;
    if (argc != 4 && !kinds) {
        fprintf(stderr, "usage: %s [--kinds] DIR THREADS REPEAT\n", argv[0]);
        return 2;
    }
    const char *dir = argv[1 + kinds];
    int threads = atoi(argv[2 + kinds]);
    int repeat = atoi(argv[3 + kinds]);
    size_t size;
    uint8_t *mesh = read_file(dir, "mesh.bin", &size);
    uint32_t nv, nt;
    memcpy(&nv, mesh, 4);
    memcpy(&nt, mesh + 4, 4);
    if (size != 8 + (size_t)nv * 12 + (size_t)nt * 12) {
        fprintf(stderr, "error: mesh.bin has %zu bytes, expected %zu\n", size,
                8 + (size_t)nv * 12 + (size_t)nt * 12);
        return 1;
    }
    const float *pos = (const float *)(mesh + 8);
    const uint32_t *idx = (const uint32_t *)(mesh + 8 + (size_t)nv * 12);

    char cfg[64];
    snprintf(cfg, sizeof cfg, "threads=%d", threads);
    RTCDevice dev = rtcNewDevice(cfg);
    if (!dev) {
        fprintf(stderr, "error: rtcNewDevice failed (%d)\n", rtcGetDeviceError(NULL));
        return 1;
    }
    rtcSetDeviceMemoryMonitorFunction(dev, monitor, NULL);
    omp_set_num_threads(threads);
    if (kinds) return kinds_main(dev, dir, threads, repeat, pos, nv, idx, nt);
    Rays primary = read_rays(dir, "primary.bin");
    Rays shadow = read_rays(dir, "shadow.bin");

    double build_medium = INFINITY, build_high = INFINITY, t;
    for (int i = 0; i < repeat; i++) {
        RTCScene s = build(dev, pos, nv, idx, nt, RTC_BUILD_QUALITY_MEDIUM, RTC_SCENE_FLAG_NONE, &t);
        if (t < build_medium) build_medium = t;
        rtcReleaseScene(s);
    }
    RTCScene scene = NULL;
    long long bytes = 0;
    for (int i = 0; i < repeat; i++) {
        if (scene) rtcReleaseScene(scene);
        long long before = atomic_load(&g_bytes);
        scene = build(dev, pos, nv, idx, nt, RTC_BUILD_QUALITY_HIGH, RTC_SCENE_FLAG_NONE, &t);
        bytes = atomic_load(&g_bytes) - before;
        if (t < build_high) build_high = t;
    }

    long long hits1, hits16, occ1, occ16;
    double p1c, p16c, s1c, s16c;
    double p1 = best(repeat, scene, primary, intersect1, &hits1, &p1c);
    double p16 = best(repeat, scene, primary, intersect16_coherent, &hits16, &p16c);
    double s1 = best(repeat, scene, shadow, occluded1, &occ1, &s1c);
    double s16 = best(repeat, scene, shadow, occluded16, &occ16, &s16c);
    RTCScene robust = build(dev, pos, nv, idx, nt, RTC_BUILD_QUALITY_HIGH, RTC_SCENE_FLAG_ROBUST, &t);
    long long rhits1, rocc1, unused;
    double rp1c, rp16c, rs1c, rs16c;
    double rp1 = best(repeat, robust, primary, intersect1, &rhits1, &rp1c);
    double rp16 = best(repeat, robust, primary, intersect16_coherent, &unused, &rp16c);
    double rs1 = best(repeat, robust, shadow, occluded1, &rocc1, &rs1c);
    double rs16 = best(repeat, robust, shadow, occluded16, &unused, &rs16c);
    rtcReleaseScene(robust);
    printf("embree threads=%d build_high_s=%.4f build_medium_s=%.4f primary1_mrays=%.3f "
           "primary16_mrays=%.3f shadow1_mrays=%.3f shadow16_mrays=%.3f primary_hits=%lld "
           "primary_hits16=%lld shadow_occluded=%lld shadow_occluded16=%lld bytes_per_tri=%.1f "
           "primary1_cpu_mrays=%.3f primary16_cpu_mrays=%.3f shadow1_cpu_mrays=%.3f "
           "shadow16_cpu_mrays=%.3f robust_primary1_mrays=%.3f robust_primary16_mrays=%.3f "
           "robust_shadow1_mrays=%.3f robust_shadow16_mrays=%.3f robust_primary_hits=%lld "
           "robust_shadow_occluded=%lld robust_primary1_cpu_mrays=%.3f "
           "robust_primary16_cpu_mrays=%.3f robust_shadow1_cpu_mrays=%.3f "
           "robust_shadow16_cpu_mrays=%.3f\n",
           threads, build_high, build_medium, primary.n / p1 / 1e6, primary.n / p16 / 1e6,
           shadow.n / s1 / 1e6, shadow.n / s16 / 1e6, hits1, hits16, occ1, occ16,
           (double)bytes / nt, primary.n / p1c / 1e6, primary.n / p16c / 1e6,
           shadow.n / s1c / 1e6, shadow.n / s16c / 1e6, primary.n / rp1 / 1e6,
           primary.n / rp16 / 1e6, shadow.n / rs1 / 1e6, shadow.n / rs16 / 1e6, rhits1, rocc1,
           primary.n / rp1c / 1e6, primary.n / rp16c / 1e6, shadow.n / rs1c / 1e6,
           shadow.n / rs16c / 1e6);
    rtcReleaseScene(scene);
    rtcReleaseDevice(dev);
    return 0;
}

/* The --kinds form (see the top of the file): one line of key=value pairs, per kind its ray
 * count, hits (occluded for shadow rays) and rays per wall and CPU second, in the default
 * high-quality scene and (robust_) in the robust one. */
static int kinds_main(RTCDevice dev, const char *dir, int threads, int repeat,
                      const float *pos, uint32_t nv, const uint32_t *idx, uint32_t nt) {
    static const char *names[4] = {"camera", "shadow", "reflection", "refraction"};
    double t;
    RTCScene scenes[2] = {
        build(dev, pos, nv, idx, nt, RTC_BUILD_QUALITY_HIGH, RTC_SCENE_FLAG_NONE, &t),
        build(dev, pos, nv, idx, nt, RTC_BUILD_QUALITY_HIGH, RTC_SCENE_FLAG_ROBUST, &t),
    };
    printf("embree_kinds threads=%d triangles=%u", threads, nt);
    for (int robust = 0; robust < 2; robust++) {
        const char *prefix = robust ? "robust_" : "";
        long long all_rays = 0;
        double all_s = 0, all_cpu = 0;
        for (int k = 0; k < 4; k++) {
            char file[64];
            snprintf(file, sizeof file, "%s.bin", names[k]);
            Rays rays = read_rays(dir, file);
            int shadow = k == 1;
            long long count;
            double cpu;
            double s = best(repeat, scenes[robust], rays, shadow ? occluded1 : intersect1, &count,
                            &cpu);
            printf(" %s%s_rays=%u %s%s_%s=%lld %s%s_mrays=%.3f %s%s_cpu_mrays=%.3f", prefix,
                   names[k], rays.n, prefix, names[k], shadow ? "occluded" : "hits", count, prefix,
                   names[k], rays.n / s / 1e6, prefix, names[k], rays.n / cpu / 1e6);
            all_rays += rays.n;
            all_s += s;
            all_cpu += cpu;
        }
        printf(" %sall_rays=%lld %sall_mrays=%.3f %sall_cpu_mrays=%.3f", prefix, all_rays, prefix,
               all_rays / all_s / 1e6, prefix, all_rays / all_cpu / 1e6);
    }
    printf("\n");
    rtcReleaseScene(scenes[0]);
    rtcReleaseScene(scenes[1]);
    rtcReleaseDevice(dev);
    return 0;
}
