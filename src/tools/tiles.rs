//! Region renders that merge exactly: the `--crop` / `--tile` flags of
//! `dofray render`, what a tile records in its EXR header, and
//! `dofray merge`.
//!
//! # Windows and tiles
//!
//! `--crop X0,Y0,X1,Y1` is a window of the full image in pixels, origin at
//! the top-left corner, half-open (`X1`, `Y1` excluded). `--tile I/N` is
//! tile `I` (0-based, `0 ≤ I < N`, the numbering of Slurm array indices)
//! of the `N` tiles of [`tile_grid`]: the grid `C × R = N` with the most
//! square tiles, numbered row-major from the top-left. Either gives an EXR
//! whose data window is the window and whose display window is the full
//! image; its pixels are bit-identical to the same pixels of the full
//! render (see [`crate::render::Settings::render_window`] for adaptive
//! sampling).
//!
//! # What a tile records
//!
//! Besides the render's metadata ([`render_metadata`]): [`CROP_KEY`],
//! [`FULL_SIZE_KEY`], `dofray:scene_hash` ([`scene_hash`]), `dofray:tile` (`I/N`, with `--tile`), and the view of 8-bit outputs
//! (`dofray:view_exposure_ev`, `dofray:view_tonemap`), so that a merge to
//! PNG shows the image as a full PNG render would. A frame of an animated
//! scene also has its `dofray:frame` identity ([`FRAME_KEY`]), that of
//! the whole frame, which the merged frame keeps (so `render --resume`
//! of the sequence counts it as complete).
//!
//! # Merging
//!
//! [`merge`] reads every tile, checks that they belong to one render (the
//! settings of [`MUST_AGREE`] and every other recorded key, the layers,
//! then the scene hash; an error names each setting that differs) and
//! cover the full image exactly once (no overlap, no gap), and writes the
//! full image atomically: EXR pixel data and layers bit-identical to a
//! single-machine render, or a PNG tone-mapped as a PNG render of the
//! scene is.
//!
//! [`render_metadata`]: crate::render::output::render_metadata

use super::frames::FRAME_KEY;
use super::{Error, UsageError};
use crate::denoise::{Denoiser, Quality};
use crate::io::image::tonemap::{Tonemap, View};
use crate::io::image::{
    self as image_io, CROP_KEY, FULL_SIZE_KEY, Format, Layer, OutputImage, RgbImage,
    read_exr_windowed,
};
use crate::render::Settings;
use crate::render::output::output_files;
use crate::render::window::{Window, tile, tile_grid};
use crate::scene::file::SceneDescription;
use glam::Vec3;
use std::fmt;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Metadata key of the scene hash ([`scene_hash`]).
pub const SCENE_HASH_KEY: &str = "dofray:scene_hash";
/// Metadata key of `--tile I/N`.
pub const TILE_KEY: &str = "dofray:tile";
/// Metadata keys of the view of 8-bit outputs (exposure, EV; tone curve).
pub const VIEW_EV_KEY: &str = "dofray:view_exposure_ev";
pub const VIEW_TONEMAP_KEY: &str = "dofray:view_tonemap";

/// The settings every tile of one image must agree on, in the order a
/// merge compares them; then come every other key the tiles record (the
/// camera's and lens's) but [`PER_TILE`], the layers, and last the
/// [`SCENE_HASH_KEY`], which catches what no key records.
pub const MUST_AGREE: &[&str] = &[
    FULL_SIZE_KEY,
    FRAME_KEY,
    "dofray:spp",
    "dofray:seed",
    "dofray:sampler",
    "dofray:filter",
    "dofray:max_depth",
    "dofray:lens_light_sampling",
    "dofray:aovs",
    "dofray:adaptive_min_spp",
    "dofray:adaptive_max_spp",
    "dofray:adaptive_threshold",
    "dofray:adaptive_confidence",
    VIEW_EV_KEY,
    VIEW_TONEMAP_KEY,
];

/// The keys that differ between the tiles of one render (their window,
/// number and mean samples per pixel).
pub const PER_TILE: &[&str] = &[CROP_KEY, TILE_KEY, "dofray:mean_spp"];

/// A region flag of `dofray render`, as given.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Region {
    /// `--crop X0,Y0,X1,Y1`.
    Crop(String),
    /// `--tile I/N`.
    Tile(String),
}

/// The window a region flag picks in a `width × height` image, and the
/// tile `(I, N)` for `--tile`; bad input naming the flag when the crop is
/// malformed, empty or outside the image, or the tile does not exist.
pub fn resolve(
    region: &Region,
    width: u32,
    height: u32,
) -> Result<(Window, Option<(u32, u32)>), UsageError> {
    let bad = |m: String| UsageError::Region(m);
    match region {
        Region::Crop(s) => {
            let w = Window::parse(s).map_err(|e| bad(format!("--crop {e}")))?;
            if w.is_empty() {
                return Err(bad(format!(
                    "--crop {w} is empty (X1 must exceed X0 and Y1 exceed Y0; the window is half-open)"
                )));
            }
            if !w.fits(width, height) {
                return Err(bad(format!(
                    "--crop {w} is outside the {width}x{height} image (X1 ≤ {width}, Y1 ≤ {height}; pixels, half-open, origin top-left)"
                )));
            }
            Ok((w, None))
        }
        Region::Tile(s) => {
            let (i, n) = s
                .split_once('/')
                .and_then(|(i, n)| {
                    Some((i.trim().parse::<u32>().ok()?, n.trim().parse::<u32>().ok()?))
                })
                .ok_or_else(|| bad(format!("--tile '{s}' is not I/N (tile I of N, 0-based)")))?;
            if n == 0 {
                return Err(bad(format!("--tile {i}/{n}: N must be at least 1")));
            }
            if i >= n {
                return Err(bad(format!(
                    "--tile {i}/{n}: tiles are numbered 0 to {} (0-based, as Slurm array indices)",
                    n - 1
                )));
            }
            let (cols, rows) = tile_grid(n, width, height);
            let w = tile(i, n, width, height).ok_or_else(|| {
                bad(format!(
                    "--tile {i}/{n}: the {cols}x{rows} grid of {n} tiles has empty tiles in a {width}x{height} image"
                ))
            })?;
            Ok((w, Some((i, n))))
        }
    }
}

/// The scene hash tiles record: FNV-1a (64 bits, hex) of the dofray
/// version and the effective scene description (the file's values with
/// the command-line flags laid over them, as Rust debug text, which lists
/// every field in declaration order; maps are ordered), with the thread
/// count removed (it does not change the image). Two renders with the same
/// hash, spp, seed and sampler give the same pixels. Assets (meshes,
/// images) are named by path, not hashed by content.
pub fn scene_hash(description: &SceneDescription) -> String {
    let mut d = description.clone();
    d.render.threads = None;
    let text = format!("dofray {}\n{d:?}", env!("CARGO_PKG_VERSION"));
    format!("{:016x}", fnv1a(text.as_bytes()))
}

/// FNV-1a, 64 bits.
fn fnv1a(bytes: &[u8]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for &b in bytes {
        h ^= u64::from(b);
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}

/// The metadata a crop or tile render adds to its EXR (see the module
/// docs), in this order.
pub fn tile_metadata(
    settings: &Settings,
    window: Window,
    tile: Option<(u32, u32)>,
    hash: &str,
) -> Vec<(String, String)> {
    let mut m = vec![
        (CROP_KEY.to_string(), window.to_string()),
        (
            FULL_SIZE_KEY.to_string(),
            format!("{}x{}", settings.width, settings.height),
        ),
        (SCENE_HASH_KEY.to_string(), hash.to_string()),
    ];
    if let Some((i, n)) = tile {
        m.push((TILE_KEY.to_string(), format!("{i}/{n}")));
    }
    m.push((
        VIEW_EV_KEY.to_string(),
        settings.view.exposure_ev.to_string(),
    ));
    m.push((
        VIEW_TONEMAP_KEY.to_string(),
        settings.view.tonemap.name().to_string(),
    ));
    m
}

/// What `dofray merge` wrote.
#[derive(Clone, Debug)]
pub struct MergeSummary {
    pub output: PathBuf,
    pub sidecar: Option<PathBuf>,
    pub width: u32,
    pub height: u32,
    pub tiles: usize,
    /// Wall-clock seconds (read, check, denoise, write).
    pub seconds: f64,
    /// What `--denoise` did.
    pub denoised: Option<super::denoise::Report>,
}

impl fmt::Display for MergeSummary {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if let Some(s) = &self.sidecar {
            writeln!(f, "wrote AOVs to {}", s.display())?;
        }
        write!(
            f,
            "merged {} tiles into {} ({}x{}) in {:.2} s",
            self.tiles,
            self.output.display(),
            self.width,
            self.height,
            self.seconds
        )?;
        if let Some(d) = &self.denoised {
            write!(f, "\ndenoised with {} in {:.3} s", d.what, d.seconds)?;
        }
        Ok(())
    }
}

/// One tile as read.
struct Tile {
    path: PathBuf,
    window: Window,
    image: OutputImage,
}

impl Tile {
    fn get(&self, key: &str) -> Option<&str> {
        self.image
            .metadata
            .iter()
            .find(|(k, _)| k == key)
            .map(|(_, v)| v.as_str())
    }
}

/// The arguments of `dofray merge`.
#[derive(Clone, Debug, clap::Args)]
pub struct MergeArgs {
    /// The tile EXRs (dofray render --crop / --tile), in any order.
    #[arg(required = true)]
    pub tiles: Vec<PathBuf>,
    /// The full image (.exr, or .png tone-mapped as the tiles' scene says).
    #[arg(short, long)]
    pub output: PathBuf,
    /// Denoise the merged image (tiles are never denoised one by one): the
    /// tiles must carry the albedo and normal layers (render them with
    /// --denoise or --aov albedo,normal). `--denoise` is quality high, or
    /// `--denoise=balanced|fast`.
    #[arg(long, value_name = "QUALITY", num_args = 0..=1, require_equals = true,
          default_missing_value = "high", value_parser = parse_quality)]
    pub denoise: Option<Quality>,
    /// Print nothing but errors.
    #[arg(short, long)]
    pub quiet: bool,
}

/// A denoise quality name (`high`, `balanced`, `fast`), for clap.
fn parse_quality(s: &str) -> Result<Quality, String> {
    Quality::from_name(s).ok_or_else(|| {
        format!(
            "unknown quality '{s}' (expected one of: {})",
            Quality::NAMES.join(", ")
        )
    })
}

/// `dofray merge TILES... -o OUTPUT`: see the module docs. Bad input
/// (exit code 2, nothing written) when a tile cannot be read, is not a
/// dofray crop, or the tiles disagree, overlap or leave pixels uncovered;
/// the error lists the tiles concerned.
pub fn merge(
    paths: &[PathBuf],
    output: &Path,
    denoise: Option<Quality>,
) -> Result<MergeSummary, Error> {
    let start = Instant::now();
    let bad = |m: String| Error::Usage(UsageError::Merge(m));
    super::error::check_output(output, super::OutputRole::Image)?;
    let format = Format::from_path(output);
    if !matches!(format, Some(Format::Exr | Format::Png)) {
        return Err(bad(format!(
            "-o {}: merge writes .exr or .png",
            output.display()
        )));
    }
    if paths.is_empty() {
        return Err(bad("no tiles given".into()));
    }
    let mut tiles = Vec::with_capacity(paths.len());
    for p in paths {
        if paths.iter().filter(|q| *q == p).count() > 1 {
            return Err(bad(format!("tile '{}' is given twice", p.display())));
        }
        let w = read_exr_windowed(p).map_err(|e| bad(format!("{e} (a tile)")))?;
        let tile = Tile {
            path: p.clone(),
            window: w.data_window,
            image: w.image,
        };
        for key in [CROP_KEY, SCENE_HASH_KEY, FULL_SIZE_KEY] {
            if tile.get(key).is_none() {
                return Err(bad(format!(
                    "'{}' is not a dofray tile: no {key} in its header (render tiles with dofray render --crop or --tile to an .exr)",
                    p.display()
                )));
            }
        }
        if tile.get(CROP_KEY) != Some(tile.window.to_string().as_str())
            || tile.get(FULL_SIZE_KEY)
                != Some(format!("{}x{}", w.display_size.0, w.display_size.1).as_str())
        {
            return Err(bad(format!(
                "'{}': its data window {} in {}x{} does not match its {CROP_KEY} {} / {FULL_SIZE_KEY} {}",
                p.display(),
                tile.window,
                w.display_size.0,
                w.display_size.1,
                tile.get(CROP_KEY).unwrap_or("?"),
                tile.get(FULL_SIZE_KEY).unwrap_or("?")
            )));
        }
        tiles.push(tile);
    }
    check_agree(&tiles).map_err(bad)?;
    let (fw, fh) = parse_size(tiles[0].get(FULL_SIZE_KEY).unwrap_or("")).ok_or_else(|| {
        bad(format!(
            "'{}': bad {FULL_SIZE_KEY}",
            tiles[0].path.display()
        ))
    })?;
    check_coverage(&tiles, fw, fh).map_err(bad)?;
    let denoiser = match denoise {
        Some(q) => Some((merge_denoiser(&tiles[0], fw, fh)?, q)),
        None => None,
    };
    let mut image = assemble(&tiles, fw, fh);
    let view = view_of(&tiles[0]).map_err(bad)?;
    let denoised = match denoiser {
        Some((d, q)) => {
            let threads = std::thread::available_parallelism().map_or(1, |n| n.get()) as u32;
            match super::denoise::apply(d, q, &mut image, threads) {
                Ok(r) => Some(r),
                Err(source) => {
                    // The merged samples are kept: the noisy image is the output.
                    image_io::write_outputs(&output_files(output, image, view))
                        .map_err(Error::Write)?;
                    return Err(Error::DenoiseFailed {
                        source,
                        kept: output.to_path_buf(),
                    });
                }
            }
        }
        None => None,
    };
    let files = output_files(output, image, view);
    image_io::write_outputs(&files).map_err(Error::Write)?;
    Ok(MergeSummary {
        output: output.to_path_buf(),
        sidecar: files.get(1).map(|(p, _)| p.clone()),
        width: fw,
        height: fh,
        tiles: tiles.len(),
        seconds: start.elapsed().as_secs_f64(),
        denoised,
    })
}

/// The denoiser of `merge --denoise`, once the tiles are known to carry
/// the guides (every tile has the layers of `first`, checked by the
/// agreement) and the image is large enough: before any merging is done.
fn merge_denoiser(first: &Tile, width: u32, height: u32) -> Result<&'static Denoiser, Error> {
    for guide in ["albedo", "normal"] {
        if !first.image.layers.iter().any(|l| l.name == guide) {
            return Err(Error::Usage(UsageError::Merge(format!(
                "--denoise needs the '{guide}' layer in the tiles ('{}' has none): render the tiles with --denoise or --aov albedo,normal",
                first.path.display()
            ))));
        }
    }
    if width.min(height) < crate::denoise::MIN_SIDE {
        return Err(crate::denoise::DenoiseError::TooSmall { width, height }.into());
    }
    Ok(Denoiser::shared()?)
}

fn parse_size(s: &str) -> Option<(u32, u32)> {
    let (a, b) = s.split_once('x')?;
    Some((a.parse().ok()?, b.parse().ok()?))
}

/// The tiles agree on every recorded setting and on their layers (see
/// [`MUST_AGREE`]), else the error names each one that differs with its
/// values and the tiles that have them; only when none does, on the
/// [`SCENE_HASH_KEY`].
fn check_agree(tiles: &[Tile]) -> Result<(), String> {
    let mut names = Vec::new();
    let mut lines = Vec::new();
    for key in agreement_keys(tiles) {
        if let Some(groups) = differs(tiles, &key, |t| t.get(&key).map(str::to_string)) {
            lines.extend(groups);
            names.push(short(&key).to_string());
        }
    }
    if let Some(groups) = differs(tiles, "layers", |t| Some(layers_of(t))) {
        lines.extend(groups);
        names.push("layers".into());
    }
    if names.is_empty() {
        let Some(groups) = differs(tiles, SCENE_HASH_KEY, |t| {
            t.get(SCENE_HASH_KEY).map(str::to_string)
        }) else {
            return Ok(());
        };
        return Err(format!(
            "the tiles are not of one render: every setting they record agrees, but their scene_hash differs (shapes, materials, lights or another key the tiles do not record, or the dofray version):\n  {}",
            groups.join("\n  ")
        ));
    }
    let verb = if names.len() == 1 {
        "differs"
    } else {
        "differ"
    };
    Err(format!(
        "the tiles are not of one render (their {} {verb}):\n  {}",
        names.join(", "),
        lines.join("\n  ")
    ))
}

/// [`MUST_AGREE`], then every other key any tile records in the first
/// tile's order, without [`PER_TILE`] and [`SCENE_HASH_KEY`].
fn agreement_keys(tiles: &[Tile]) -> Vec<String> {
    let mut keys: Vec<String> = MUST_AGREE.iter().map(|k| k.to_string()).collect();
    for t in tiles {
        for (k, _) in &t.image.metadata {
            let skip = PER_TILE.contains(&k.as_str()) || k == SCENE_HASH_KEY;
            if !skip && !keys.contains(k) {
                keys.push(k.clone());
            }
        }
    }
    keys
}

/// When the tiles do not all have the same `value` (`None`: the key is
/// absent): a line `NAME = VALUE: 'TILE', …` per value.
fn differs(
    tiles: &[Tile],
    key: &str,
    value: impl Fn(&Tile) -> Option<String>,
) -> Option<Vec<String>> {
    let mut groups: Vec<(String, Vec<String>)> = Vec::new();
    for t in tiles {
        let v = value(t).unwrap_or_else(|| "(none)".into());
        let name = format!("'{}'", t.path.display());
        match groups.iter_mut().find(|(g, _)| *g == v) {
            Some((_, list)) => list.push(name),
            None => groups.push((v, vec![name])),
        }
    }
    (groups.len() > 1).then(|| {
        groups
            .iter()
            .map(|(v, ps)| format!("{} = {v}: {}", short(key), ps.join(", ")))
            .collect()
    })
}

/// A metadata key without its `dofray:` prefix.
fn short(key: &str) -> &str {
    key.strip_prefix("dofray:").unwrap_or(key)
}

/// A tile's layers as `NAME(CH,…) …`.
fn layers_of(t: &Tile) -> String {
    t.image
        .layers
        .iter()
        .map(|l| format!("{}({})", l.name, l.channels.join(",")))
        .collect::<Vec<_>>()
        .join(" ")
}

/// The tiles cover the `width × height` image exactly once: no two share a
/// pixel, and none is missing; the error lists the overlapping pairs, or
/// the uncovered pixels' bounding box and count (and, for tiles of
/// `--tile I/N`, the missing tile numbers).
fn check_coverage(tiles: &[Tile], width: u32, height: u32) -> Result<(), String> {
    let mut overlaps = Vec::new();
    for (i, a) in tiles.iter().enumerate() {
        for b in &tiles[i + 1..] {
            if a.window.overlaps(&b.window) {
                overlaps.push(format!(
                    "'{}' ({}) and '{}' ({})",
                    a.path.display(),
                    a.window,
                    b.path.display(),
                    b.window
                ));
            }
        }
    }
    if !overlaps.is_empty() {
        return Err(format!(
            "overlapping tiles (windows X0,Y0,X1,Y1):\n  {}",
            overlaps.join("\n  ")
        ));
    }
    let covered: u64 = tiles.iter().map(|t| t.window.pixels() as u64).sum();
    let total = u64::from(width) * u64::from(height);
    if covered == total {
        return Ok(());
    }
    let mut mask = vec![false; total as usize];
    for t in tiles {
        for y in t.window.y0..t.window.y1 {
            for x in t.window.x0..t.window.x1 {
                mask[(y * width + x) as usize] = true;
            }
        }
    }
    let (mut x0, mut y0, mut x1, mut y1) = (width, height, 0, 0);
    for y in 0..height {
        for x in 0..width {
            if !mask[(y * width + x) as usize] {
                (x0, y0, x1, y1) = (x0.min(x), y0.min(y), x1.max(x + 1), y1.max(y + 1));
            }
        }
    }
    let mut missing = String::new();
    let tile_of = |t: &Tile| {
        t.get(TILE_KEY)
            .and_then(|s| s.split_once('/'))
            .and_then(|(i, n)| Some((i.parse::<u32>().ok()?, n.parse::<u32>().ok()?)))
    };
    if let Some((_, n)) = tile_of(&tiles[0])
        && tiles
            .iter()
            .all(|t| tile_of(t).is_some_and(|(_, m)| m == n))
    {
        let have: Vec<u32> = tiles
            .iter()
            .filter_map(|t| tile_of(t).map(|x| x.0))
            .collect();
        let absent: Vec<String> = (0..n)
            .filter(|i| !have.contains(i))
            .map(|i| format!("{i}/{n}"))
            .collect();
        missing = format!("; missing tiles: {}", absent.join(", "));
    }
    Err(format!(
        "the tiles do not cover the {width}x{height} image: {} pixels uncovered, within {x0},{y0},{x1},{y1}{missing}",
        total - covered
    ))
}

/// The full image: each tile's pixels and layers at its window; the
/// metadata of the first tile without the tile's own keys, `dofray:mean_spp`
/// the pixel-weighted mean of the tiles'.
fn assemble(tiles: &[Tile], width: u32, height: u32) -> OutputImage {
    let n = width as usize * height as usize;
    let mut pixels = vec![Vec3::ZERO; n];
    let first = &tiles[0].image;
    let mut layers: Vec<Layer> = first
        .layers
        .iter()
        .map(|l| Layer {
            name: l.name.clone(),
            channels: l.channels.clone(),
            data: vec![0.0; n * l.channels.len()],
        })
        .collect();
    let mut spp_weighted = 0.0f64;
    for t in tiles {
        let w = t.window;
        let tw = w.width() as usize;
        for y in w.y0..w.y1 {
            let src = (y - w.y0) as usize * tw;
            let dst = (y * width + w.x0) as usize;
            pixels[dst..dst + tw].copy_from_slice(&t.image.rgb.pixels[src..src + tw]);
            for (out, l) in layers.iter_mut().zip(&t.image.layers) {
                let c = l.channels.len();
                out.data[dst * c..(dst + tw) * c].copy_from_slice(&l.data[src * c..(src + tw) * c]);
            }
        }
        let mean: f64 = t
            .get("dofray:mean_spp")
            .and_then(|v| v.parse().ok())
            .unwrap_or(0.0);
        spp_weighted += mean * w.pixels() as f64;
    }
    let own = [
        CROP_KEY,
        FULL_SIZE_KEY,
        TILE_KEY,
        VIEW_EV_KEY,
        VIEW_TONEMAP_KEY,
    ];
    let metadata = first
        .metadata
        .iter()
        .filter(|(k, _)| !own.contains(&k.as_str()))
        .map(|(k, v)| {
            if k == "dofray:mean_spp" {
                (k.clone(), format!("{:.3}", spp_weighted / n as f64))
            } else {
                (k.clone(), v.clone())
            }
        })
        .collect();
    OutputImage {
        rgb: RgbImage {
            width,
            height,
            pixels,
        },
        layers,
        metadata,
    }
}

/// The view of 8-bit outputs a tile records.
fn view_of(t: &Tile) -> Result<View, String> {
    let ev = t.get(VIEW_EV_KEY).and_then(|v| v.parse::<f32>().ok());
    let tm = t.get(VIEW_TONEMAP_KEY).and_then(Tonemap::from_name);
    match (ev, tm) {
        (Some(exposure_ev), Some(tonemap)) => Ok(View {
            exposure_ev,
            tonemap,
        }),
        _ => Err(format!(
            "'{}': no valid {VIEW_EV_KEY} / {VIEW_TONEMAP_KEY} in its header",
            t.path.display()
        )),
    }
}
