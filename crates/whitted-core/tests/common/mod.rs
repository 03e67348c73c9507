//! Scene-building helpers shared by the integration tests.
#![allow(dead_code)]

use whitted_core::*;

/// A scene under construction: materials by index, primitives, lights.
pub(crate) struct SceneBuilder {
    pub(crate) geometry: Geometry,
    pub(crate) materials: Vec<Material>,
    pub(crate) lights: Vec<Light>,
    pub(crate) ambient: Rgb,
    pub(crate) background: Rgb,
}

impl Default for SceneBuilder {
    fn default() -> Self {
        SceneBuilder {
            geometry: Geometry::default(),
            materials: vec![],
            lights: vec![],
            ambient: Rgb::BLACK,
            background: Rgb::BLACK,
        }
    }
}

impl SceneBuilder {
    pub(crate) fn material(&mut self, m: Material) -> MaterialId {
        self.materials.push(m);
        MaterialId(self.materials.len() as u32 - 1)
    }

    pub(crate) fn add(&mut self, shape: Shape, material: MaterialId) -> &mut Self {
        self.geometry.root.prims.push(Primitive { shape, material });
        self
    }

    /// Adds `shape` inside an instance placed by `xf`.
    pub(crate) fn add_instanced(
        &mut self,
        shape: Shape,
        material: MaterialId,
        xf: Transform,
    ) -> &mut Self {
        let group = self.geometry.add_group(Group {
            prims: vec![Primitive { shape, material }],
            accel: Accel::default(),
        });
        self.geometry.add_instance(group, xf);
        self
    }

    pub(crate) fn point_light(
        &mut self,
        position: Vec3,
        color: Rgb,
        attenuation: Attenuation,
    ) -> &mut Self {
        self.lights.push(Light::Point(PointLight {
            position,
            color,
            attenuation,
        }));
        self
    }

    pub(crate) fn build(self, camera: Camera) -> Scene {
        Scene::new(
            self.geometry,
            self.materials,
            self.lights,
            self.ambient,
            self.background,
            camera,
        )
        .expect("valid test scene")
    }
}

pub(crate) fn sphere(center: Vec3, radius: f32) -> Shape {
    Shape::Sphere(Sphere { center, radius })
}

pub(crate) fn plane(point: Vec3, normal: Vec3) -> Shape {
    Shape::Plane(Plane::new(point, normal))
}

pub(crate) fn perspective(from: Vec3, at: Vec3, fov: f32) -> Camera {
    Camera::perspective(CameraFrame::new(from, at - from, Vec3::Y).unwrap(), fov)
}

pub(crate) fn orthographic(from: Vec3, dir: Vec3, up: Vec3, size: f32) -> Camera {
    Camera::Orthographic {
        frame: CameraFrame::new(from, dir, up).unwrap(),
        size,
    }
}

pub(crate) fn config(width: u32, height: u32) -> RenderConfig {
    RenderConfig {
        width,
        height,
        ..Default::default()
    }
}

pub(crate) fn render_image(scene: &Scene, cfg: &RenderConfig) -> Image {
    render(scene, cfg, &|_, _| {}).image
}

pub(crate) fn assert_rgb_close(got: Rgb, want: Rgb, rel: f32, what: &str) {
    for (g, w) in [(got.r, want.r), (got.g, want.g), (got.b, want.b)] {
        let tol = rel * w.abs().max(1e-3);
        assert!(
            (g - w).abs() <= tol,
            "{what}: got {got:?}, want {want:?} (relative tolerance {rel})"
        );
    }
}
