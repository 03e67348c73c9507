# %% [markdown]
# # A tour of whitted from Python
#
# Run it as a script (`python examples/tour.py`, figures go to `examples/out/`) or cell by cell
# in Jupyter / VS Code (the `# %%` markers). Needs `pip install '.[notebook,dask]'`.
#
# It renders, shows output variables, prints the ray tree of a pixel, compares recursion depth,
# Fresnel modes and anti-aliasing settings side by side, and renders on a Dask cluster.

# %%
from pathlib import Path

import matplotlib

if __name__ == "__main__":
    matplotlib.use("Agg")  # a script writes files; a notebook shows figures inline
import matplotlib.pyplot as plt
import numpy as np

import whitted

ROOT = Path(__file__).resolve().parents[1] if "__file__" in globals() else Path.cwd()
OUT = ROOT / "examples" / "out"
OUT.mkdir(parents=True, exist_ok=True)

scene = whitted.load(ROOT / "scenes" / "whitted_1980.toml")
scene  # in a notebook this shows a preview (Scene._repr_png_)

# %% Render: a float32 (H, W, 3) array of linear radiance, with a tqdm bar in notebooks.
img = scene.render(width=480, height=270, progress=True)
print(img.shape, img.dtype, "max radiance", float(img.max()))
whitted.save(OUT / "whitted.png", img)
whitted.show(img)  # displayed as a PNG in Jupyter

# %% Output variables: depth, normals and rays per pixel.
out = scene.render(width=480, height=270, aovs=["depth", "normal", "rays"])
fig, axes = plt.subplots(1, 3, figsize=(12, 2.6))
depth = np.where(np.isfinite(out["depth"]), out["depth"], np.nan)
axes[0].imshow(depth, cmap="viridis")
axes[0].set_title("depth")
axes[1].imshow(out["normal"] * 0.5 + 0.5)
axes[1].set_title("normal")
im = axes[2].imshow(out["rays"], cmap="inferno")
axes[2].set_title("rays per pixel")
fig.colorbar(im, ax=axes[2])
for ax in axes:
    ax.axis("off")
fig.savefig(OUT / "aovs.png", dpi=80, bbox_inches="tight")

# %% Comparing settings side by side: recursion depth, then Fresnel weighting.
def compare(title, variants, path):
    fig, axes = plt.subplots(1, len(variants), figsize=(3.2 * len(variants), 2.2))
    for ax, (label, kwargs) in zip(axes, variants):
        ax.imshow(whitted.to_srgb8(scene.render(width=320, height=180, **kwargs)))
        ax.set_title(label)
        ax.axis("off")
    fig.suptitle(title)
    fig.savefig(path, dpi=80, bbox_inches="tight")


compare("max_depth", [(f"depth {d}", {"max_depth": d}) for d in range(4)], OUT / "depths.png")
compare("Fresnel", [(f, {"fresnel": f}) for f in ("none", "schlick", "exact")], OUT / "fresnel.png")

# %% Anti-aliasing: samplers and reconstruction filters at 16 samples per pixel, and Whitted's
# adaptive supersampling, with a zoom on the checkerboard's far edge.
def compare_aa(variants, path, crop=(slice(60, 120), slice(180, 300))):
    fig, axes = plt.subplots(2, len(variants), figsize=(3.2 * len(variants), 4.0))
    for col, (label, kwargs) in enumerate(variants):
        view = whitted.to_srgb8(scene.render(width=320, height=180, **kwargs))
        axes[0, col].imshow(view)
        axes[0, col].set_title(label)
        axes[1, col].imshow(view[crop], interpolation="nearest")
        for ax in axes[:, col]:
            ax.axis("off")
    fig.savefig(path, dpi=80, bbox_inches="tight")


compare_aa(
    [
        ("1 spp, centre", {"spp": 1}),
        ("16 spp grid", {"spp": 16, "sampler": "grid"}),
        ("16 spp jittered", {"spp": 16, "sampler": "jittered"}),
        ("16 spp sobol, mitchell", {"spp": 16, "sampler": "sobol", "filter": "mitchell"}),
        ("adaptive 0.1:2", {"adaptive": "0.1:2"}),
    ],
    OUT / "anti_aliasing.png",
)

# %% The ray tree of one pixel (through the glass sphere): every ray, what it hit, and its
# contribution; the contributions add up to the pixel.
tree = whitted.trace_pixel(scene, 112, 100, width=320, height=180)
for node in tree["samples"][0]["nodes"]:
    hit = "miss" if node["hit"] is None else f"hit at t={node['t']:.3f}"
    print("  " * node["depth"] + f"{node['kind']:<12} {hit:<16} contribution {np.round(node['contribution'], 4)}")
print("pixel radiance", tree["samples"][0]["radiance"])

# %% How different are they? The largest per-channel difference, as a heat map.
a = scene.render(width=320, height=180, fresnel="schlick")
b = scene.render(width=320, height=180, fresnel="exact")
diff = np.abs(a - b).max(axis=-1)
plt.figure(figsize=(4, 2.4))
plt.imshow(diff, cmap="magma")
plt.colorbar(label="max |schlick - exact|")
plt.axis("off")
plt.savefig(OUT / "fresnel_diff.png", dpi=80, bbox_inches="tight")

# %% The same render on a Dask cluster: identical bytes.
# Two workers in this process (threads: the renderer releases the GIL). Worker *processes*
# (processes=True, the default) work in a notebook or under `if __name__ == "__main__":`, but a
# plain script would be re-imported by each of them.
try:
    from dask.distributed import Client, LocalCluster

    import whitted.distributed
except ImportError:
    print("dask is not installed: pip install '.[dask]'")
else:
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=False,
                      dashboard_address="127.0.0.1:0") as cluster, Client(cluster) as client:
        dist = whitted.distributed.render(scene, client, width=480, height=270, tile_size=32)
    print("distributed == local:", dist.tobytes() == img.tobytes())
