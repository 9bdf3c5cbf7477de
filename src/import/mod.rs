//! Importers: whole assets written by other tools (glTF 2.0, OBJ + MTL)
//! read into one file-format-independent [`Imported`] scene fragment:
//! triangle meshes with a material each, the materials in glTF's
//! metallic-roughness terms, decoded images, cameras and lights, and the
//! warnings the file deserves. The scene builder
//! ([`crate::scene::build`]) places a fragment with the `[[shapes]]`
//! transform and turns it into runtime shapes, materials and lights.
//!
//! # Conventions
//!
//! * Space: each part's mesh is in the file's world space (every node
//!   transform of the hierarchy already applied; a mirroring node
//!   transform reverses the triangle winding, so the front stays the
//!   front). glTF is +y up, metres, right-handed; dofray keeps the
//!   coordinates as they are.
//! * Texture coordinates follow dofray's image textures: `(0, 0)` is the
//!   bottom-left corner of an image, v up. glTF's (top-left, v down) uvs
//!   are stored as `(u, 1 − v)`; OBJ's are already v up.
//! * Images are decoded to linear RGB with the sRGB EOTF (colour data);
//!   [`data_image`] gives back the stored values for data textures
//!   (metallic-roughness, normal maps).
//! * Lights: see [`ImportedLight`] for the photometric conversion.

pub mod gltf;
pub mod obj;

use crate::geometry::mesh::Mesh;
use crate::io::image::RgbImage;
use crate::io::image::srgb::linear_to_srgb;
use glam::{Mat4, Vec2, Vec3};
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// Luminous efficacy used to turn photometric glTF light units into
/// dofray's radiometric ones: 683 lm/W (the SI definition of the candela,
/// at 540 THz ≈ 555 nm). `1 cd = 1/683 W/sr`, `1 lx = 1/683 W/m²`.
pub const LUMENS_PER_WATT: f32 = 683.0;

/// What an importer read from one file.
#[derive(Clone, Debug, Default)]
pub struct Imported {
    /// Triangle meshes, each with one material.
    pub parts: Vec<ImportedPart>,
    pub materials: Vec<ImportedMaterial>,
    /// Decoded images, referred to by [`TextureRef::image`].
    pub images: Vec<Arc<RgbImage>>,
    pub cameras: Vec<ImportedCamera>,
    pub lights: Vec<ImportedLight>,
    /// What was ignored or replaced (unsupported optional extensions,
    /// missing MTL or texture files, ...), each naming the file and the
    /// element.
    pub warnings: Vec<String>,
}

impl Imported {
    /// Bounds of every part's vertices, file world space (`(min, max)`;
    /// `None` without vertices).
    pub fn bounds(&self) -> Option<(Vec3, Vec3)> {
        let mut it = self.parts.iter().flat_map(|p| p.mesh.positions.iter());
        let first = *it.next()?;
        Some(it.fold((first, first), |(a, b), p| (a.min(*p), b.max(*p))))
    }
}

/// One triangle mesh with its material.
#[derive(Clone, Debug)]
pub struct ImportedPart {
    /// The shape name it becomes (glTF: the node's name, else its mesh's;
    /// OBJ: the material's), unique within the file; `None` if the file
    /// names nothing.
    pub name: Option<String>,
    pub mesh: Arc<Mesh>,
    /// Index into [`Imported::materials`]; `None`: the default material.
    pub material: Option<usize>,
    /// Other names `focus_on` finds it by, as the file spells them (glTF:
    /// its node's and its mesh's names, shared by every primitive of the
    /// mesh and not made unique).
    pub aliases: Vec<String>,
    /// Its origin, file world space: glTF, its node's origin (what
    /// Blender's focus object focuses on); OBJ, the file's origin.
    pub origin: Vec3,
}

/// An image texture: which image, which uv set, and the affine map of
/// `KHR_texture_transform` (in glTF's uv convention).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TextureRef {
    /// Index into [`Imported::images`].
    pub image: usize,
    /// The uv set (`TEXCOORD_n`): 0 or 1 (dofray meshes carry two; the
    /// glTF importer reads a higher set as 0, with a warning).
    pub uv_set: u32,
    pub transform: UvTransform,
}

/// `KHR_texture_transform`: `uv' = T(offset) · R(rotation) · S(scale) · uv`
/// in glTF's uv space (v down), rotation in radians counter-clockwise as
/// the extension defines it. Identity when absent.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct UvTransform {
    pub offset: Vec2,
    pub rotation: f32,
    pub scale: Vec2,
}

impl Default for UvTransform {
    fn default() -> Self {
        Self {
            offset: Vec2::ZERO,
            rotation: 0.0,
            scale: Vec2::ONE,
        }
    }
}

impl UvTransform {
    /// True for the identity map.
    pub fn is_identity(&self) -> bool {
        *self == Self::default()
    }

    /// The map applied to a glTF uv (v down), as the extension's matrix
    /// `T·R·S` does.
    pub fn apply(&self, uv: Vec2) -> Vec2 {
        let s = uv * self.scale;
        let (sin, cos) = self.rotation.sin_cos();
        Vec2::new(cos * s.x + sin * s.y, -sin * s.x + cos * s.y) + self.offset
    }
}

/// A material in glTF 2.0's metallic-roughness terms (the OBJ importer
/// maps MTL keys onto the same fields; docs/import.md lists how).
#[derive(Clone, Debug, PartialEq)]
pub struct ImportedMaterial {
    /// The file's name for it (for warnings).
    pub name: String,
    /// Linear RGB in [0, 1], multiplied by the texture when there is one.
    pub base_color: Vec3,
    /// Base colour alpha (coverage) in [0, 1]; dofray renders opaque
    /// surfaces (a warning names materials with alpha < 1).
    pub alpha: f32,
    pub base_color_texture: Option<TextureRef>,
    /// In [0, 1].
    pub metallic: f32,
    /// Perceptual roughness in [0, 1] (α = roughness²).
    pub roughness: f32,
    /// glTF packing: roughness in G, metallic in B (linear data).
    pub metallic_roughness_texture: Option<TextureRef>,
    /// A tangent-space normal map (linear data) and its scale.
    pub normal_texture: Option<(TextureRef, f32)>,
    /// Emitted radiance, W·m⁻²·sr⁻¹ (factor × `KHR_materials_emissive_strength`).
    pub emission: Vec3,
    pub emission_texture: Option<TextureRef>,
    /// `KHR_materials_transmission` factor in [0, 1].
    pub transmission: f32,
    /// Transmission in R (linear data).
    pub transmission_texture: Option<TextureRef>,
    /// `KHR_materials_ior` (default 1.5).
    pub ior: f32,
    /// Thin-walled transmission (no refraction): glTF's reading of a
    /// transmitting material without `KHR_materials_volume` (or with a
    /// zero `thicknessFactor`).
    pub thin: bool,
}

impl ImportedMaterial {
    /// Whether any of its textures reads uv set `set`.
    pub fn uses_uv_set(&self, set: u32) -> bool {
        [
            self.base_color_texture,
            self.metallic_roughness_texture,
            self.normal_texture.map(|(t, _)| t),
            self.emission_texture,
            self.transmission_texture,
        ]
        .iter()
        .flatten()
        .any(|t| t.uv_set == set)
    }

    /// glTF 2.0's default material (a primitive without `material`):
    /// base colour 1, metallic 1, roughness 1, no emission.
    pub fn gltf_default() -> Self {
        Self {
            name: "glTF default material".into(),
            base_color: Vec3::ONE,
            alpha: 1.0,
            base_color_texture: None,
            metallic: 1.0,
            roughness: 1.0,
            metallic_roughness_texture: None,
            normal_texture: None,
            emission: Vec3::ZERO,
            emission_texture: None,
            transmission: 0.0,
            transmission_texture: None,
            ior: 1.5,
            thin: true,
        }
    }

    /// The material of OBJ faces without `usemtl` or whose MTL is
    /// missing: grey diffuse (base 0.8, metallic 0, roughness 1).
    pub fn obj_default(name: &str) -> Self {
        Self {
            name: name.into(),
            base_color: Vec3::splat(0.8),
            metallic: 0.0,
            ..Self::gltf_default()
        }
    }
}

/// A perspective camera: placement and vertical field of view.
#[derive(Clone, Debug, PartialEq)]
pub struct ImportedCamera {
    /// The node's name, else the camera's; unique within the file.
    pub name: String,
    /// Camera to file world: the camera looks down its −z, +y up.
    pub to_world: Mat4,
    /// Vertical field of view, radians.
    pub yfov: f32,
    /// Width / height, if the file gives it.
    pub aspect_ratio: Option<f32>,
}

/// A punctual light, converted to dofray's radiometric units with
/// [`LUMENS_PER_WATT`]: glTF point and spot intensities are candela
/// (lm/sr) → `W/sr = cd/683`; directional intensity is lux (lm/m²) →
/// `W/m² = lx/683`; times the light's linear RGB colour.
#[derive(Clone, Debug, PartialEq)]
pub enum ImportedLight {
    Point {
        position: Vec3,
        /// W/sr per channel.
        intensity: Vec3,
    },
    Spot {
        position: Vec3,
        /// Unit direction the cone points to (the node's −z).
        direction: Vec3,
        /// W/sr per channel on the axis.
        intensity: Vec3,
        /// Cone angles from the axis, radians: full intensity inside
        /// `inner`, none outside `outer`.
        inner: f32,
        outer: f32,
    },
    Directional {
        /// Unit direction the light travels (the node's −z).
        direction: Vec3,
        /// W/m² per channel on a surface facing the light.
        irradiance: Vec3,
    },
}

/// Why a file could not be imported: the file, the element
/// (`meshes[3].primitives[0].indices`, `buffers[1].uri`, or empty for the
/// file as a whole) and what is wrong.
#[derive(Clone, Debug, PartialEq)]
pub struct ImportError {
    pub file: PathBuf,
    pub element: String,
    pub message: String,
}

impl std::fmt::Display for ImportError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "'{}'", self.file.display())?;
        if !self.element.is_empty() {
            write!(f, ": {}", self.element)?;
        }
        write!(f, ": {}", self.message)
    }
}

impl std::error::Error for ImportError {}

/// The importer of a file by its extension (case-insensitive): `.gltf`
/// and `.glb` → glTF, `.obj` → OBJ + MTL.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Importer {
    Gltf,
    Obj,
}

impl Importer {
    pub fn from_path(path: &Path) -> Option<Self> {
        let ext = path.extension()?.to_str()?.to_ascii_lowercase();
        match ext.as_str() {
            "gltf" | "glb" => Some(Self::Gltf),
            "obj" => Some(Self::Obj),
            _ => None,
        }
    }
}

/// Reads `path` with the importer of its extension.
pub fn load(path: &Path) -> Result<Imported, ImportError> {
    let fail = |message: String| ImportError {
        file: path.to_path_buf(),
        element: String::new(),
        message,
    };
    match Importer::from_path(path) {
        Some(Importer::Gltf) => gltf::load(path),
        Some(Importer::Obj) => obj::load(path),
        None => Err(fail(match not_read(path, &[]) {
            Some(m) => format!("is {m}"),
            None => "unsupported file type (expected .gltf, .glb or .obj)".into(),
        })),
    }
}

/// The warning for a texture whose image cannot be read or decoded, the
/// one policy of every importer: the material renders without it, with
/// the slot's factor alone. `slot` names the texture (`map_Kd`,
/// `materials[0].normalTexture`), `why` the image and what failed.
pub(crate) fn texture_warning(file: &Path, material: &str, slot: &str, why: &str) -> String {
    format!(
        "'{}': material '{material}': {slot}: {why}; rendered without this texture (its factor alone)",
        file.display()
    )
}

/// Files of other tools that Blender imports but dofray does not read:
/// extensions (lowercase) and what the file is.
const FOREIGN_EXTENSIONS: &[(&[&str], &str)] = &[
    (&["blend", "blend1"], "a Blender file"),
    (&["fbx"], "an FBX file"),
    (&["usd", "usda", "usdc", "usdz"], "a USD file"),
    (&["abc"], "an Alembic file"),
    (&["3ds"], "a 3D Studio file"),
    (&["dae"], "a COLLADA file"),
    (&["stl"], "an STL file"),
    (&["max"], "a 3ds Max file"),
    (&["c4d"], "a Cinema 4D file"),
    (&["ma", "mb"], "a Maya file"),
];

/// The first bytes of such files, whatever their name.
const FOREIGN_MAGIC: &[(&[u8], &str)] = &[
    (b"BLENDER", "a Blender file"),
    (b"Kaydara FBX Binary", "an FBX file"),
    (b"PXR-USDC", "a USD file"),
    (b"Ogawa", "an Alembic file"),
];

/// The first bytes of gzip and zstd streams: how Blender compresses a
/// `.blend` (gzip before 3.0, zstd since), under whatever name.
const COMPRESSED_MAGIC: &[&[u8]] = &[b"\x1f\x8b", b"\x28\xb5\x2f\xfd"];

/// What a compressed file is said to be.
const COMPRESSED: &str =
    "a gzip- or zstd-compressed file (Blender saves compressed .blend files so)";

/// How to export glTF from Blender with what dofray needs.
const BLENDER_EXPORT_HINT: &str = "File > Export > glTF 2.0 (.glb/.gltf), with Include > Cameras and Punctual Lights checked (for glass: a thickness under the material's Volume, so that KHR_materials_volume is written; docs/import.md)";

/// When `path` (whose first bytes are `head`, or `&[]`) is a file of
/// another tool that dofray does not read (a `.blend`, also gzip- or
/// zstd-compressed, `.fbx`, USD, Maya, …), or a glTF file under another
/// extension (a GLB or glTF JSON named `.toml`): what it is and what to
/// do, as the end of a sentence naming the file ("'x.blend' is …").
pub fn not_read(path: &Path, head: &[u8]) -> Option<String> {
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase);
    if let Some(m) = gltf_under_another_name(ext.as_deref(), head) {
        return Some(m);
    }
    let by_ext = FOREIGN_EXTENSIONS
        .iter()
        .find(|(exts, _)| ext.as_deref().is_some_and(|e| exts.contains(&e)));
    let by_magic = FOREIGN_MAGIC.iter().find(|(m, _)| head.starts_with(m));
    let compressed = COMPRESSED_MAGIC
        .iter()
        .any(|m| head.starts_with(m))
        .then_some(COMPRESSED);
    let kind = by_magic
        .map(|m| m.1)
        .or(by_ext.map(|e| e.1))
        .or(compressed)?;
    let how = match kind {
        "a Blender file" => "export glTF from Blender",
        COMPRESSED => "if it is a .blend, open it in Blender and export glTF",
        _ => "import it into Blender (File > Import) and export glTF",
    };
    Some(format!(
        "{kind}, which dofray does not read: {how} with {BLENDER_EXPORT_HINT}"
    ))
}

/// A GLB (magic `glTF`) or glTF JSON (an object with an `"asset"`) whose
/// extension `ext` (lowercase) is neither `.glb` nor `.gltf`: what it is
/// and how to read it, for [`not_read`].
fn gltf_under_another_name(ext: Option<&str>, head: &[u8]) -> Option<String> {
    if matches!(ext, Some("glb" | "gltf")) {
        return None;
    }
    let json =
        head.trim_ascii_start().starts_with(b"{") && head.windows(7).any(|w| w == b"\"asset\"");
    let (kind, ext) = if head.starts_with(b"glTF") {
        ("a binary glTF (GLB) file", "glb")
    } else if json {
        ("a glTF (JSON) file", "gltf")
    } else {
        return None;
    };
    Some(format!(
        "{kind} under another name: rename it to .{ext} to render it on its own, or import it into a scene file ([[shapes]] type = \"gltf\", file = \"….{ext}\")"
    ))
}

/// The stored values of an image decoded as colour (the sRGB EOTF undone
/// per channel, [`linear_to_srgb`]): what a data texture (metallic-
/// roughness, normal map, transmission) holds, in [0, 1].
pub fn data_image(img: &RgbImage) -> RgbImage {
    RgbImage {
        width: img.width,
        height: img.height,
        pixels: img
            .pixels
            .iter()
            .map(|c| {
                Vec3::new(
                    linear_to_srgb(c.x),
                    linear_to_srgb(c.y),
                    linear_to_srgb(c.z),
                )
                .clamp(Vec3::ZERO, Vec3::ONE)
            })
            .collect(),
    }
}

/// `base`, or `base#2`, `base#3`, ... : the first not in `taken` (which
/// it then joins).
pub(crate) fn unique_name(base: &str, taken: &mut std::collections::HashSet<String>) -> String {
    if taken.insert(base.to_string()) {
        return base.to_string();
    }
    for k in 2.. {
        let n = format!("{base}#{k}");
        if taken.insert(n.clone()) {
            return n;
        }
    }
    unreachable!()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn texture_transform_matches_the_extension_matrix() {
        // KHR_texture_transform's example: offset (0.5, 0), rotation π/2,
        // scale (2, 2): uv (1, 0) → S (2, 0) → R (0, −2) → T (0.5, −2).
        let t = UvTransform {
            offset: Vec2::new(0.5, 0.0),
            rotation: std::f32::consts::FRAC_PI_2,
            scale: Vec2::splat(2.0),
        };
        let uv = t.apply(Vec2::new(1.0, 0.0));
        assert!((uv - Vec2::new(0.5, -2.0)).length() < 1e-6, "{uv}");
        assert!(UvTransform::default().is_identity());
    }

    #[test]
    fn files_of_other_tools_are_known_by_extension_or_magic() {
        let m = not_read(Path::new("a.BLEND"), &[]).expect("a .blend");
        assert!(m.starts_with("a Blender file") && m.contains("File > Export > glTF 2.0"));
        assert!(not_read(Path::new("scene.toml"), b"BLENDER-v404").is_some());
        let fbx = not_read(Path::new("chair"), b"Kaydara FBX Binary  \0").expect("FBX");
        assert!(fbx.starts_with("an FBX file") && fbx.contains("File > Import"));
        assert!(not_read(Path::new("x.usdz"), &[]).is_some());
        for maya in ["rig.ma", "rig.MB", "room.max", "set.c4d"] {
            let m = not_read(Path::new(maya), &[]).expect(maya);
            assert!(m.contains("File > Import"), "{maya}: {m}");
        }
        // Compressed .blend files (zstd since Blender 3.0, gzip before):
        // the extension says Blender; under another name, the magic.
        let zstd = b"\x28\xb5\x2f\xfd\x04\x58";
        let m = not_read(Path::new("a.blend"), zstd).expect("zstd .blend");
        assert!(m.starts_with("a Blender file"), "{m}");
        for head in [&zstd[..], b"\x1f\x8b\x08\x00"] {
            let m = not_read(Path::new("scene.toml"), head).expect("compressed");
            assert!(m.starts_with("a gzip- or zstd-compressed file"), "{m}");
            assert!(m.contains("File > Export > glTF 2.0"), "{m}");
        }
        // glTF under another name: by its magic or its JSON.
        let glb = not_read(Path::new("scene.toml"), b"glTF\x02\0\0\0").expect("GLB");
        assert!(glb.starts_with("a binary glTF (GLB) file") && glb.contains(".glb"));
        let json = not_read(Path::new("scene.toml"), b" {\"asset\": {}}").expect("JSON");
        assert!(json.starts_with("a glTF (JSON) file") && json.contains(".gltf"));
        assert_eq!(not_read(Path::new("a.glb"), b"glTF\x02\0\0\0"), None);
        assert_eq!(not_read(Path::new("a.gltf"), b"{\"asset\": {}}"), None);
        for ok in ["scene.toml", "a.glb", "a.obj", "a.ply", "noext"] {
            assert_eq!(not_read(Path::new(ok), b"[film]"), None, "{ok}");
        }
    }

    #[test]
    fn names_are_made_unique() {
        let mut taken = std::collections::HashSet::new();
        assert_eq!(unique_name("Cube", &mut taken), "Cube");
        assert_eq!(unique_name("Cube", &mut taken), "Cube#2");
        assert_eq!(unique_name("Cube", &mut taken), "Cube#3");
        assert_eq!(unique_name("Cube#2x", &mut taken), "Cube#2x");
    }

    #[test]
    fn data_images_give_back_the_stored_values() {
        let img = RgbImage {
            width: 1,
            height: 1,
            pixels: vec![Vec3::new(
                crate::io::image::srgb::srgb_to_linear(0.2),
                crate::io::image::srgb::srgb_to_linear(128.0 / 255.0),
                1.0,
            )],
        };
        let d = data_image(&img).pixels[0];
        assert!(
            (d - Vec3::new(0.2, 128.0 / 255.0, 1.0)).abs().max_element() < 1e-5,
            "{d}"
        );
    }
}
