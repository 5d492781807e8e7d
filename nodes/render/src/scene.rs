//! The scene description a user writes (RON, inline in the node's params or in its own file):
//! a pinhole camera, named N-band materials, objects (mesh files or generated shapes) with a
//! transform and a material, the environment's rotation and scale, and an optional flat
//! "illumination k" (the first term of the seed paper's eq. 2).
//!
//! ```ron
//! (
//!     camera: (look_from: (0, 1, 4), look_at: (0, 0, 0), up: (0, 1, 0), vfov_deg: 35),
//!     materials: {
//!         "paint": GlossyPaint(reflectance: Sample("red_paint"), roughness: 0.05, ior: 1.5),
//!         "floor": Diffuse(reflectance: Flat(0.5)),
//!     },
//!     objects: [
//!         (shape: Obj(path: "car.obj"), material: "paint",
//!          transform: (translate: (0, 0, 0), rotate_deg: (0, 30, 0), scale: (1, 1, 1))),
//!         (shape: Plane(size: 20), material: "floor"),
//!     ],
//!     environment: (rotation_deg: 90, scale: 1),
//!     illumination: Some(Directional(direction: (0, -1, 0), k: 1)),
//! )
//! ```
//!
//! Every struct denies unknown fields, so a typo is an error with a position, not a silently
//! ignored setting (pbrt-v4's `ReportUnused`). Every field has a default, so `(objects:
//! [(shape: UvSphere(…))])` alone renders: the default camera, and objects without a
//! `material` get [`DEFAULT_MATERIAL`], a grey diffuse. Each struct is renamed for serde to
//! the field a user writes, so errors say "in `camera`", not a Rust type name. The user's
//! guide is `docs/scene.md`; its examples are run by the tests.

use std::collections::BTreeMap;
use std::f32::consts::PI;

use glam::{Mat4, Quat, Vec3};
use serde::{Deserialize, Deserializer, Serialize, Serializer};

use super::shapes::Shape;

fn one() -> f32 {
    1.0
}
fn ones() -> [f32; 3] {
    [1.0; 3]
}
fn up_y() -> [f32; 3] {
    [0.0, 1.0, 0.0]
}
fn ior_default() -> f32 {
    1.5
}
fn default_material_name() -> String {
    DEFAULT_MATERIAL.to_string()
}

/// The material of an object that names none: `Diffuse(reflectance: Flat(0.5))`, unless the
/// scene defines a material of this name itself.
pub const DEFAULT_MATERIAL: &str = "default";

/// A pinhole camera. The image size is the node's `width` × `height` params (one source of
/// truth, so `--set trace.width=…` always wins); `vfov_deg` is the *vertical* field of view
/// (Mitsuba 3: `fov_axis = "y"`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default, rename = "camera")]
pub struct CameraDesc {
    pub look_from: [f32; 3],
    pub look_at: [f32; 3],
    #[serde(default = "up_y")]
    pub up: [f32; 3],
    pub vfov_deg: f32,
}

/// From (0, 1, 4) towards the origin (looking along −Z, 14° down), 35° vertical field.
impl Default for CameraDesc {
    fn default() -> Self {
        CameraDesc {
            look_from: [0.0, 1.0, 4.0],
            look_at: [0.0; 3],
            up: up_y(),
            vfov_deg: 35.0,
        }
    }
}

/// Where an N-band reflectance comes from.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename = "reflectance")]
pub enum Reflectance {
    /// A named sample of the `materials` input (N-band values from `band_project`).
    Sample(String),
    /// The same value in every band.
    Flat(f32),
    /// Explicit band values; must have exactly N entries.
    Bands(Vec<f32>),
}

/// An N-band material. `roughness` is the GGX α (Mitsuba 3's `alpha`, pbrt's unremapped
/// roughness); 0 makes the lobe a perfect mirror.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, rename = "material")]
pub enum MaterialDesc {
    /// Lambertian, f = ρ/π.
    Diffuse { reflectance: Reflectance },
    /// Lambertian base ρ under a clear dielectric GGX coat (see `bsdf.rs` for the layering).
    GlossyPaint {
        reflectance: Reflectance,
        #[serde(default)]
        roughness: f32,
        #[serde(default = "ior_default")]
        ior: f32,
    },
    /// GGX conductor with Schlick Fresnel, F0 = the N-band reflectance.
    Metal {
        reflectance: Reflectance,
        #[serde(default)]
        roughness: f32,
    },
    /// The seed paper's model, F = f·(k + f_back(mirror direction)) (its eq. 3 with u = k).
    PaperGloss {
        reflectance: Reflectance,
        #[serde(default = "one")]
        k: f32,
    },
}

impl MaterialDesc {
    pub fn reflectance(&self) -> &Reflectance {
        match self {
            MaterialDesc::Diffuse { reflectance }
            | MaterialDesc::GlossyPaint { reflectance, .. }
            | MaterialDesc::Metal { reflectance, .. }
            | MaterialDesc::PaperGloss { reflectance, .. } => reflectance,
        }
    }
}

/// Object-to-world: scale, then rotate about X, then Y, then Z (degrees), then translate.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default, rename = "transform")]
pub struct TransformDesc {
    pub translate: [f32; 3],
    pub rotate_deg: [f32; 3],
    #[serde(default = "ones")]
    pub scale: [f32; 3],
}

impl Default for TransformDesc {
    fn default() -> Self {
        TransformDesc {
            translate: [0.0; 3],
            rotate_deg: [0.0; 3],
            scale: [1.0; 3],
        }
    }
}

impl TransformDesc {
    /// M = T · Rz · Ry · Rx · S.
    pub fn matrix(&self) -> Mat4 {
        let [rx, ry, rz] = self.rotate_deg.map(|d| d * PI / 180.0);
        let q = Quat::from_rotation_z(rz) * Quat::from_rotation_y(ry) * Quat::from_rotation_x(rx);
        Mat4::from_scale_rotation_translation(Vec3::from(self.scale), q, Vec3::from(self.translate))
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, rename = "object")]
pub struct ObjectDesc {
    pub shape: Shape,
    /// A key of the scene's `materials`; default [`DEFAULT_MATERIAL`].
    #[serde(default = "default_material_name")]
    pub material: String,
    #[serde(default)]
    pub transform: TransformDesc,
}

/// How the `env` input is placed: rotated by `rotation_deg` about the world's +Y axis and
/// multiplied by `scale`. The mapping is Mitsuba 3's `envmap`: u = atan2(x, −z)/2π,
/// v = acos(y)/π, row 0 at the zenith. So the image centre (u = ½) faces +Z, u = ¼ faces +X,
/// and the seam (the left and right edges, u = 0) lies towards −Z.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default, rename = "environment")]
pub struct EnvironmentDesc {
    pub rotation_deg: f32,
    pub scale: f32,
}

impl Default for EnvironmentDesc {
    fn default() -> Self {
        EnvironmentDesc {
            rotation_deg: 0.0,
            scale: 1.0,
        }
    }
}

/// A flat light, `w = [k, …, k]` in every band (seed paper, Step A).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, rename = "illumination")]
pub enum IlluminationDesc {
    /// A distant light travelling along `direction` (pbrt/Mitsuba convention: the direction
    /// of propagation) with irradiance k on a surface facing it.
    Directional { direction: [f32; 3], k: f32 },
    /// Uniform radiance k from every direction, seen by reflected rays but not by camera rays,
    /// so the background stays the environment's reflectance f_back.
    Ambient { k: f32 },
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, rename = "scene")]
pub struct SceneDesc {
    #[serde(default)]
    pub camera: CameraDesc,
    #[serde(default)]
    pub materials: BTreeMap<String, MaterialDesc>,
    #[serde(default)]
    pub objects: Vec<ObjectDesc>,
    #[serde(default)]
    pub environment: EnvironmentDesc,
    #[serde(default)]
    pub illumination: Option<IlluminationDesc>,
}

fn finite3(v: [f32; 3]) -> bool {
    v.iter().all(|x| x.is_finite())
}

impl SceneDesc {
    /// Checks that need neither files nor inputs; each message names the object or material.
    pub fn check(&self) -> Result<(), String> {
        let c = &self.camera;
        if !finite3(c.look_from) || !finite3(c.look_at) || !finite3(c.up) {
            return Err("camera: look_from, look_at and up must be finite".into());
        }
        let fwd = Vec3::from(c.look_at) - Vec3::from(c.look_from);
        if fwd.length_squared() == 0.0 {
            return Err("camera: look_from equals look_at".into());
        }
        if fwd.cross(Vec3::from(c.up)).length_squared() <= 1e-12 * fwd.length_squared() {
            return Err("camera: `up` is parallel to the viewing direction".into());
        }
        if !(c.vfov_deg > 0.0 && c.vfov_deg < 180.0) {
            return Err(format!(
                "camera: vfov_deg must be in (0, 180), got {}",
                c.vfov_deg
            ));
        }
        for (name, m) in &self.materials {
            let err = |msg: String| Err(format!("material `{name}`: {msg}"));
            match m.reflectance() {
                Reflectance::Flat(v) if !(v.is_finite() && *v >= 0.0) => {
                    return err(format!("reflectance must be finite and ≥ 0, got {v}"))
                }
                Reflectance::Bands(b) if b.iter().any(|v| !(v.is_finite() && *v >= 0.0)) => {
                    return err("band values must be finite and ≥ 0".into())
                }
                _ => {}
            }
            match *m {
                MaterialDesc::GlossyPaint { roughness, ior, .. } => {
                    if !(0.0..=1.0).contains(&roughness) {
                        return err(format!("roughness must be in [0, 1], got {roughness}"));
                    }
                    if !(ior > 1.0 && ior <= 4.0) {
                        return err(format!("ior must be in (1, 4], got {ior}"));
                    }
                }
                MaterialDesc::Metal { roughness, .. } if !(0.0..=1.0).contains(&roughness) => {
                    return err(format!("roughness must be in [0, 1], got {roughness}"));
                }
                MaterialDesc::PaperGloss { k, .. } if !(k.is_finite() && k >= 0.0) => {
                    return err(format!("k must be finite and ≥ 0, got {k}"));
                }
                _ => {}
            }
        }
        for (i, o) in self.objects.iter().enumerate() {
            if !self.materials.contains_key(&o.material) && o.material != DEFAULT_MATERIAL {
                let known: Vec<&str> = self.materials.keys().map(|s| s.as_str()).collect();
                return Err(format!(
                    "object {i}: unknown material `{}` (the scene defines: {})",
                    o.material,
                    known.join(", ")
                ));
            }
            let t = &o.transform;
            if !finite3(t.translate) || !finite3(t.rotate_deg) || !finite3(t.scale) {
                return Err(format!("object {i}: transform must be finite"));
            }
            if t.scale.contains(&0.0) {
                return Err(format!("object {i}: a zero scale flattens the object"));
            }
        }
        let e = &self.environment;
        if !(e.rotation_deg.is_finite() && e.scale.is_finite() && e.scale >= 0.0) {
            return Err("environment: rotation_deg and scale must be finite, scale ≥ 0".into());
        }
        match &self.illumination {
            Some(IlluminationDesc::Directional { direction, k }) => {
                if !finite3(*direction) || Vec3::from(*direction).length_squared() == 0.0 {
                    return Err("illumination: direction must be finite and non-zero".into());
                }
                if !(k.is_finite() && *k >= 0.0) {
                    return Err(format!("illumination: k must be finite and ≥ 0, got {k}"));
                }
            }
            Some(IlluminationDesc::Ambient { k }) if !(k.is_finite() && *k >= 0.0) => {
                return Err(format!("illumination: k must be finite and ≥ 0, got {k}"));
            }
            _ => {}
        }
        Ok(())
    }
}

impl SceneDesc {
    /// The scene with [`DEFAULT_MATERIAL`] defined when an object uses it and the scene does
    /// not define it: what the renderer is given.
    pub fn with_defaults(mut self) -> SceneDesc {
        if self.objects.iter().any(|o| o.material == DEFAULT_MATERIAL) {
            self.materials
                .entry(DEFAULT_MATERIAL.to_string())
                .or_insert(MaterialDesc::Diffuse {
                    reflectance: Reflectance::Flat(0.5),
                });
        }
        self
    }
}

/// The node's `scene` param: a path to a RON scene file (relative to the graph's folder), or
/// the scene inline. In RON: `scene: "car.ron"` or `scene: (camera: (…), objects: […])`.
#[derive(Clone, Debug, PartialEq)]
pub enum SceneSource {
    File(String),
    Inline(Box<SceneDesc>),
}

impl Serialize for SceneSource {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        match self {
            SceneSource::File(p) => s.serialize_str(p),
            SceneSource::Inline(d) => d.serialize(s),
        }
    }
}

impl<'de> Deserialize<'de> for SceneSource {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> serde::de::Visitor<'de> for V {
            type Value = SceneSource;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("a scene file path (string) or an inline scene `(camera: …, …)`")
            }
            fn visit_str<E: serde::de::Error>(self, v: &str) -> Result<SceneSource, E> {
                Ok(SceneSource::File(v.to_string()))
            }
            fn visit_map<A: serde::de::MapAccess<'de>>(
                self,
                map: A,
            ) -> Result<SceneSource, A::Error> {
                SceneDesc::deserialize(serde::de::value::MapAccessDeserializer::new(map))
                    .map(|s| SceneSource::Inline(Box::new(s)))
            }
        }
        d.deserialize_any(V)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const INLINE: &str = r#"(
        camera: (look_from: (0, 1, 4), look_at: (0, 0, 0), vfov_deg: 35),
        materials: {
            "paint": GlossyPaint(reflectance: Sample("red"), roughness: 0.05),
            "floor": Diffuse(reflectance: Flat(0.5)),
        },
        objects: [
            (shape: Obj(path: "car.obj"), material: "paint",
             transform: (rotate_deg: (0, 30, 0))),
            (shape: Plane(size: 20), material: "floor"),
        ],
        illumination: Some(Directional(direction: (0, -1, 0), k: 1)),
    )"#;

    #[test]
    fn scene_source_reads_a_path_or_an_inline_scene_and_round_trips() {
        let f: SceneSource = ron::from_str(r#""scenes/car.ron""#).unwrap();
        assert_eq!(f, SceneSource::File("scenes/car.ron".into()));
        let s: SceneSource = ron::from_str(INLINE).unwrap();
        let SceneSource::Inline(d) = &s else {
            panic!("expected inline")
        };
        assert_eq!(d.objects.len(), 2);
        assert_eq!(d.camera.up, [0.0, 1.0, 0.0]);
        assert_eq!(
            d.materials["paint"],
            MaterialDesc::GlossyPaint {
                reflectance: Reflectance::Sample("red".into()),
                roughness: 0.05,
                ior: 1.5
            }
        );
        assert_eq!(d.objects[0].transform.scale, [1.0; 3]);
        d.check().unwrap();
        // Round trip: the canonical text (the cache key's view) parses back to the same scene.
        let text = ron::to_string(&s).unwrap();
        let back: SceneSource = ron::from_str(&text).unwrap();
        assert_eq!(back, s);
    }

    #[test]
    fn typos_and_bad_values_are_reported() {
        let typo = INLINE.replace("vfov_deg", "fov");
        assert!(ron::from_str::<SceneSource>(&typo).is_err());
        let s: SceneSource = ron::from_str(&INLINE.replace("\"floor\")", "\"flor\")")).unwrap();
        let SceneSource::Inline(d) = s else { panic!() };
        let e = d.check().unwrap_err();
        assert!(e.contains("unknown material `flor`"), "{e}");
        let s: SceneSource = ron::from_str(&INLINE.replace("0.05", "1.5")).unwrap();
        let SceneSource::Inline(d) = s else { panic!() };
        assert!(d
            .check()
            .unwrap_err()
            .contains("material `paint`: roughness"));
    }

    #[test]
    fn transform_applies_scale_then_rotations_then_translation() {
        // Rotating +X by 90° about Z gives +Y; scale 2 first, then translate by (0, 0, 5).
        let t = TransformDesc {
            translate: [0.0, 0.0, 5.0],
            rotate_deg: [0.0, 0.0, 90.0],
            scale: [2.0, 2.0, 2.0],
        };
        let p = t.matrix().transform_point3(Vec3::X);
        assert!((p - Vec3::new(0.0, 2.0, 5.0)).length() < 1e-5, "{p}");
        // X then Y: +Y --Rx(90)--> +Z --Ry(45)--> (sin45, 0, cos45).
        let t = TransformDesc {
            rotate_deg: [90.0, 45.0, 0.0],
            ..Default::default()
        };
        let n = t.matrix().transform_vector3(Vec3::Y);
        let h = std::f32::consts::FRAC_1_SQRT_2;
        assert!((n - Vec3::new(h, 0.0, h)).length() < 1e-5, "{n}");
    }

    #[test]
    fn a_scene_with_only_objects_gets_the_default_camera_and_material() {
        let s: SceneSource = ron::from_str("(objects: [(shape: Plane(size: 2))])").unwrap();
        let SceneSource::Inline(d) = s else { panic!() };
        assert_eq!(d.camera, CameraDesc::default());
        d.check().unwrap();
        let d = d.with_defaults();
        assert_eq!(
            d.materials[DEFAULT_MATERIAL],
            MaterialDesc::Diffuse {
                reflectance: Reflectance::Flat(0.5)
            }
        );
        // Errors name the scene field, not a Rust type.
        let e = ron::from_str::<SceneSource>("(camera: (fov: 3))").unwrap_err();
        assert!(e.to_string().contains("`camera`"), "{e}");
    }
}
