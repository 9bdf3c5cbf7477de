//! Command-line overrides, declared once: each flag with its help text (the
//! doc comment), the scene key it sets and the file's keys it clears. The
//! one declaration gives the clap arguments ([`Overrides`] derives
//! [`clap::Args`]; a binary flattens it), the table [`FLAGS`] and
//! [`Overrides::layer`], which lays the flags over the file's values.
//!
//! What the layer records ([`FlagKeys`]) answers "did a flag give key K?";
//! together with the file's own positions it is the one provenance query
//! of scene building, `Ctx::origin`, through which every error names where
//! the wrong value came from.

pub use crate::params::FlagKeys;
use crate::scene::file::{
    AdaptiveDesc, DenoiseDesc, FocusCoord, FocusOnDesc, FocusTargetDesc, LensLightDesc,
    SceneDescription,
};

/// The scene tables a flag writes to: each with its key path and the
/// function that reaches it in a description (creating `[camera]` when a
/// lens flag needs it).
mod table {
    use crate::scene::file::{FilmDesc, LensDesc, RenderDesc, SceneDescription};

    pub(super) mod render {
        use super::*;
        pub(in crate::scene) const PATH: &str = "render";
        pub(in crate::scene) fn get(d: &mut SceneDescription) -> &mut RenderDesc {
            &mut d.render
        }
    }

    pub(super) mod film {
        use super::*;
        pub(in crate::scene) const PATH: &str = "film";
        pub(in crate::scene) fn get(d: &mut SceneDescription) -> &mut FilmDesc {
            &mut d.film
        }
    }

    pub(super) mod lens {
        use super::*;
        pub(in crate::scene) const PATH: &str = "camera.lens";
        pub(in crate::scene) fn get(d: &mut SceneDescription) -> &mut LensDesc {
            &mut d.camera.get_or_insert_with(Default::default).lens
        }
    }
}

/// One command-line flag: the scene key it sets and the keys of the same
/// table it clears (a flag replaces the file's equivalent keys).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Flag {
    /// The flag, e.g. `--f-number`.
    pub flag: &'static str,
    /// Path of the table it writes to, e.g. `camera.lens`.
    pub table: &'static str,
    /// The key it sets in that table, e.g. `f_number`.
    pub key: &'static str,
    /// Keys of that table it clears, e.g. `aperture_radius`.
    pub clears: &'static [&'static str],
}

impl Flag {
    /// The full key path it sets, e.g. `camera.lens.f_number`.
    pub fn key_path(&self) -> String {
        format!("{}.{}", self.table, self.key)
    }
}

/// What the scene's warnings do: `--strict` makes them errors (exit code
/// 2). A flag of `render`, `check`, `info` and `view`, declared here once
/// ([`Overrides`] holds it; `check` flattens it alone).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, clap::Args)]
pub struct WarningPolicy {
    /// Treat the scene's warnings (a missing texture, a thin-walled glass,
    /// no lights, …) as errors: exit code 2.
    #[arg(long)]
    pub strict: bool,
}

/// Declares [`Overrides`] (the clap arguments), [`FLAGS`],
/// [`Overrides::layer`] and [`ConvergeOverrides`] (the fields marked
/// `@converge`) from one list of
/// `doc + #[arg(..)] [@converge] field: Option<T> => "--flag" sets table.key, clears k, …;`.
macro_rules! overrides {
    ($(
        $(#[$attr:meta])*
        $(@$group:ident)? $field:ident: $ty:ty => $flag:literal sets $table:ident . $key:ident
            $(, clears $($clear:ident)+)?;
    )*) => {
        converge_overrides! { @acc [] $( [$($group)?] [$(#[$attr])* $field: $ty] )* }

        /// Values given on the command line; they replace the file's (see
        /// [`FLAGS`] for the key each sets and the keys each clears).
        #[derive(Clone, Debug, Default, PartialEq, clap::Args)]
        pub struct Overrides {
            $( $(#[$attr])* pub $field: $ty, )*
            /// `--strict`, which sets no key.
            #[command(flatten)]
            pub warnings: WarningPolicy,
        }

        /// Every override flag, in declaration order.
        pub const FLAGS: &[Flag] = &[$(
            Flag {
                flag: $flag,
                table: table::$table::PATH,
                key: stringify!($key),
                clears: &[$($(stringify!($clear)),+)?],
            },
        )*];

        impl Overrides {
            /// The file's values with the flags laid over them, and which
            /// flag gave which key. Every clear happens before any set, so
            /// two flags that conflict (`--f-number` with
            /// `--aperture-radius`) both stay and their conflict is
            /// reported, naming the flag.
            pub fn layer(&self, file: &SceneDescription) -> (SceneDescription, FlagKeys) {
                let mut d = file.clone();
                $($(
                    if self.$field.is_some() {
                        let t = table::$table::get(&mut d);
                        $( t.$clear = None; )+
                    }
                )?)*
                let mut given = Vec::new();
                $(
                    if let Some(v) = &self.$field {
                        table::$table::get(&mut d).$key = Some(v.clone());
                        given.push((
                            format!("{}.{}", table::$table::PATH, stringify!($key)),
                            $flag,
                        ));
                    }
                )*
                (d, FlagKeys(given))
            }
        }
    };
}

/// Declares [`ConvergeOverrides`] and its conversion into [`Overrides`]
/// from the fields of the `overrides!` list marked `@converge`: a
/// tt-muncher, `[done fields] [group] [field] …`.
macro_rules! converge_overrides {
    (@acc [$([$(#[$attr:meta])* $field:ident: $ty:ty])*]) => {
        /// The overrides `dofray converge` takes: the image size, the seed,
        /// the threads and lens light sampling (its `--spp`, `--sampler`
        /// and `--max-depth` are its own flags, and the other overrides
        /// would change what it measures).
        #[derive(Clone, Debug, Default, PartialEq, clap::Args)]
        pub struct ConvergeOverrides {
            $( $(#[$attr])* pub $field: $ty, )*
        }

        impl From<ConvergeOverrides> for Overrides {
            fn from(o: ConvergeOverrides) -> Overrides {
                Overrides {
                    $( $field: o.$field, )*
                    ..Overrides::default()
                }
            }
        }
    };
    (@acc [$($done:tt)*] [converge] [$($field:tt)*] $($rest:tt)*) => {
        converge_overrides! { @acc [$($done)* [$($field)*]] $($rest)* }
    };
    (@acc [$($done:tt)*] [] [$($field:tt)*] $($rest:tt)*) => {
        converge_overrides! { @acc [$($done)*] $($rest)* }
    };
}

overrides! {
    /// Rays (camera samples) per pixel; replaces the scene's adaptive
    /// sampling (with a note).
    #[arg(long)]
    spp: Option<i64> => "--spp" sets render.spp;
    /// Adaptive sampling: MIN,MAX,THRESHOLD (min_spp, max_spp, threshold;
    /// replaces the scene's spp).
    #[arg(long, value_name = "MIN,MAX,THRESHOLD", value_parser = parse_adaptive)]
    adaptive: Option<AdaptiveDesc> => "--adaptive" sets render.adaptive;
    /// Maximum path segments (1 = emitters only, 2 = direct lighting, -1 =
    /// unlimited).
    #[arg(long, allow_negative_numbers = true)]
    max_depth: Option<i64> => "--max-depth" sets render.max_depth;
    /// Image width, pixels; alone, the height follows the scene's aspect
    /// ratio.
    #[arg(long)]
    @converge width: Option<i64> => "--width" sets film.width;
    /// Image height, pixels; alone, the width follows the scene's aspect
    /// ratio.
    #[arg(long)]
    @converge height: Option<i64> => "--height" sets film.height;
    /// Pixel filter: box, gaussian.
    #[arg(long)]
    filter: Option<String> => "--filter" sets film.filter;
    /// Gaussian filter: standard deviation, pixels (implies --filter
    /// gaussian).
    #[arg(long, allow_negative_numbers = true)]
    filter_sigma: Option<f64> => "--filter-sigma" sets film.filter_sigma;
    /// Gaussian filter: truncation radius, pixels (implies --filter
    /// gaussian).
    #[arg(long, allow_negative_numbers = true)]
    filter_radius: Option<f64> => "--filter-radius" sets film.filter_radius;
    /// Random seed.
    #[arg(long)]
    @converge seed: Option<i64> => "--seed" sets render.seed;
    /// Worker threads (default: all cores).
    #[arg(long)]
    @converge threads: Option<i64> => "--threads" sets render.threads;
    /// Sampler: independent, stratified, uniform, sobol, zsobol.
    #[arg(long)]
    sampler: Option<String> => "--sampler" sets render.sampler;
    /// Thin-lens aperture radius, world units.
    #[arg(long, allow_negative_numbers = true)]
    aperture_radius: Option<f64> => "--aperture-radius" sets lens.aperture_radius, clears f_number;
    /// Distance to the plane in focus along the view axis, world units.
    #[arg(long, allow_negative_numbers = true)]
    focus_distance: Option<f64> => "--focus-distance" sets lens.focus_distance,
        clears focus_at focus_on;
    /// Lens model: pinhole, thin, image-plane (the classic image-plane
    /// depth of field, docs/seed-model.md). On a scene of another model the
    /// file's keys of that model are ignored (with a note) and its aperture
    /// is converted (docs/scene-format.md).
    #[arg(long)]
    lens_model: Option<String> => "--lens-model" sets lens.model;
    /// Image-plane model: side of the square sampling grid, pixels (the
    /// write-up's "aperture size").
    #[arg(long, allow_negative_numbers = true)]
    aperture_pixels: Option<f64> => "--aperture-pixels" sets lens.aperture_pixels;
    /// Image-plane model: distance from the eye to the image plane, world
    /// units (default 1).
    #[arg(long, allow_negative_numbers = true)]
    image_plane_distance: Option<f64> => "--image-plane-distance" sets lens.image_plane_distance;
    /// Image-plane model: jitter the grid points (true, default) or use the
    /// cell centres (false: uniform sampling, banded).
    #[arg(long, value_name = "true|false")]
    jitter: Option<bool> => "--jitter" sets lens.jitter;
    /// Thin-lens f-number (aperture radius = focal length / (2N)).
    #[arg(long, allow_negative_numbers = true)]
    f_number: Option<f64> => "--f-number" sets lens.f_number, clears aperture_radius;
    /// Lens light sampling: connect the lens to the area lights for
    /// cleaner bokeh of small bright lights: to those whose image is small
    /// next to their blur (auto, default), to all (true), or lens sampling
    /// alone (false).
    #[arg(long, value_name = "auto|true|false")]
    @converge lens_light_sampling: Option<LensLightDesc> => "--lens-light-sampling" sets render.lens_light_sampling;
    /// Firefly control, off by default: the largest radiance
    /// (W·m⁻²·sr⁻¹, > 0) a sample's indirect light may bring, each sample
    /// scaled down to it keeping its hue (Cycles' "Clamp Indirect";
    /// biased).
    #[arg(long, value_name = "X", allow_negative_numbers = true)]
    clamp_indirect: Option<f64> => "--clamp-indirect" sets render.clamp_indirect;
    /// Path regularisation, off by default: after a diffuse or rough
    /// bounce, glossy and mirror lobes are widened to at least roughness R
    /// in [0, 1] (Cycles' "Filter Glossy"; biased).
    #[arg(long, value_name = "R", allow_negative_numbers = true)]
    filter_glossy: Option<f64> => "--filter-glossy" sets render.filter_glossy;
    /// Autofocus on the surface seen through pixel X,Y of the scene's own
    /// `[film]` size (whatever --width and --height), or at X%,Y% of the
    /// image.
    #[arg(long, value_name = "X,Y", value_parser = parse_pixel, allow_negative_numbers = true)]
    focus_at: Option<[FocusCoord; 2]> => "--focus-at" sets lens.focus_at, clears focus_distance focus_on;
    /// Autofocus on the nearest point of the shapes named NAME (a shape,
    /// an imported file, or a glTF node or mesh); NAME@origin focuses on
    /// their origin, as Blender's focus object does.
    #[arg(long, value_name = "NAME[@origin]", value_parser = parse_focus_on)]
    focus_on: Option<FocusOnDesc> => "--focus-on" sets lens.focus_on, clears focus_distance focus_at;
    /// Exposure of PNG outputs, stops (+1 doubles the brightness; EXR and
    /// PFM stay linear).
    #[arg(long, value_name = "EV", allow_negative_numbers = true)]
    exposure: Option<f64> => "--exposure" sets film.exposure_ev;
    /// Denoise the image with Intel Open Image Denoise (docs/denoising.md):
    /// `--denoise` (quality high) or `--denoise=balanced|fast`.
    #[arg(long, value_name = "QUALITY", num_args = 0..=1, require_equals = true,
          default_missing_value = "true")]
    denoise: Option<DenoiseDesc> => "--denoise" sets render.denoise;
    /// Do not denoise, whatever the scene file says.
    #[arg(long, num_args = 0, default_missing_value = "false", conflicts_with = "denoise")]
    no_denoise: Option<DenoiseDesc> => "--no-denoise" sets render.denoise;
    /// Tone curve of PNG outputs: clip, filmic, agx (default).
    #[arg(long)]
    tonemap: Option<String> => "--tonemap" sets film.tonemap;
    /// AOV names; replaces `[film] aovs`. Not a flag of its own here:
    /// `render --aov LIST` parses its list and sets it.
    #[arg(skip)]
    aovs: Option<Vec<String>> => "--aov" sets film.aovs;
}

/// `NAME` or `NAME@POINT` for `--focus-on`: `@origin` / `@nearest` set the
/// point (checked with the file's `point`); any other `@` is part of the
/// name.
fn parse_focus_on(s: &str) -> Result<FocusOnDesc, String> {
    match s.rsplit_once('@') {
        Some((name, point))
            if !name.is_empty() && crate::scene::focus::FocusPoint::from_name(point).is_some() =>
        {
            Ok(FocusOnDesc::Target(FocusTargetDesc {
                name: name.to_string(),
                point: Some(point.to_string()),
            }))
        }
        _ => Ok(FocusOnDesc::Name(s.to_string())),
    }
}

/// `X,Y` for `--focus-at`: each a pixel coordinate (a number) or a
/// percentage of the image (`50%`).
fn parse_pixel(s: &str) -> Result<[FocusCoord; 2], String> {
    let (x, y) = s
        .split_once(',')
        .ok_or_else(|| format!("expected X,Y (got '{s}')"))?;
    let p = |v: &str| {
        FocusCoord::parse(v.trim()).ok_or_else(|| {
            format!("'{v}' is neither a pixel coordinate (a number) nor a percentage such as 50%")
        })
    };
    Ok([p(x)?, p(y)?])
}

/// `MIN,MAX,THRESHOLD` for `--adaptive`: two integers and a number
/// (checked like the file's `adaptive` keys).
fn parse_adaptive(s: &str) -> Result<AdaptiveDesc, String> {
    let parts: Vec<&str> = s.split(',').map(str::trim).collect();
    let [min, max, threshold] = parts[..] else {
        return Err(format!(
            "expected MIN,MAX,THRESHOLD, e.g. 16,256,0.02 (got '{s}')"
        ));
    };
    let int = |v: &str, what: &str| {
        v.parse::<i64>()
            .map_err(|_| format!("{what} '{v}' is not an integer"))
    };
    Ok(AdaptiveDesc {
        min_spp: Some(int(min, "MIN")?),
        max_spp: Some(int(max, "MAX")?),
        threshold: Some(
            threshold
                .parse::<f64>()
                .map_err(|_| format!("THRESHOLD '{threshold}' is not a number"))?,
        ),
        confidence: None,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Args;

    #[test]
    fn every_flag_of_the_table_is_a_clap_argument_of_that_name() {
        let cmd = Overrides::augment_args(clap::Command::new("t"));
        let longs: Vec<String> = cmd
            .get_arguments()
            .filter_map(|a| a.get_long().map(|l| format!("--{l}")))
            .collect();
        let table: Vec<&str> = FLAGS.iter().map(|f| f.flag).collect();
        // `--aov` is parsed by `render` itself (a list with its own errors);
        // `--strict` sets no key.
        let mut expected: Vec<&str> = table.iter().copied().filter(|f| *f != "--aov").collect();
        expected.push("--strict");
        assert_eq!(longs, expected);
    }

    #[test]
    fn a_flag_sets_its_key_and_clears_the_equivalent_ones() {
        let file = crate::scene::file::parse(
            "[camera.lens]\naperture_radius = 0.1\nfocus_on = 'x'\nfocus_distance = 3\n",
        )
        .unwrap();
        let o = Overrides {
            f_number: Some(2.0),
            focus_at: Some([FocusCoord::Pixel(1.0), FocusCoord::Pixel(2.0)]),
            spp: Some(4),
            ..Default::default()
        };
        let (d, given) = o.layer(&file);
        let lens = &d.camera.as_ref().unwrap().lens;
        assert_eq!(lens.aperture_radius, None);
        assert_eq!(lens.f_number, Some(2.0));
        assert_eq!((lens.focus_distance, lens.focus_on.as_ref()), (None, None));
        assert_eq!(
            lens.focus_at,
            Some([FocusCoord::Pixel(1.0), FocusCoord::Pixel(2.0)])
        );
        assert_eq!(d.render.spp, Some(4));
        assert_eq!(given.flag_of("camera.lens.focus_at"), Some("--focus-at"));
        assert_eq!(given.flag_of("camera.lens.focus_at[1]"), Some("--focus-at"));
        assert_eq!(given.flag_of("camera.lens.focus_atx"), None);
        assert_eq!(given.flag_of("camera.lens.aperture_radius"), None);
        assert_eq!(given.flag_of("render.spp"), Some("--spp"));
    }

    #[test]
    fn no_flag_leaves_the_file_as_it_is() {
        let file = crate::scene::file::parse("[film]\nwidth = 3\n").unwrap();
        let (d, given) = Overrides::default().layer(&file);
        assert_eq!(d, file);
        assert_eq!(given, FlagKeys::default());
    }

    #[test]
    fn parses_a_pixel() {
        assert_eq!(
            parse_pixel("3, -4.5"),
            Ok([FocusCoord::Pixel(3.0), FocusCoord::Pixel(-4.5)])
        );
        assert_eq!(
            parse_pixel("50%,12.5%"),
            Ok([FocusCoord::Percent(50.0), FocusCoord::Percent(12.5)])
        );
        assert!(parse_pixel("3").is_err());
        assert!(parse_pixel("3,x%").is_err());
    }

    #[test]
    fn parses_adaptive() {
        let a = parse_adaptive("16, 256,0.02").unwrap();
        assert_eq!(
            (a.min_spp, a.max_spp, a.threshold, a.confidence),
            (Some(16), Some(256), Some(0.02), None)
        );
        assert!(parse_adaptive("16,256").is_err());
        assert!(parse_adaptive("16.5,256,0.1").is_err());
        assert!(parse_adaptive("16,256,x").is_err());
    }

    #[test]
    fn focus_on_takes_a_name_or_a_name_at_a_point() {
        let name = |s: &str| FocusOnDesc::Name(s.into());
        let at = |s: &str, p: &str| {
            FocusOnDesc::Target(FocusTargetDesc {
                name: s.into(),
                point: Some(p.into()),
            })
        };
        assert_eq!(parse_focus_on("Suzanne").unwrap(), name("Suzanne"));
        assert_eq!(
            parse_focus_on("Suzanne@origin").unwrap(),
            at("Suzanne", "origin")
        );
        assert_eq!(parse_focus_on("a@b@nearest").unwrap(), at("a@b", "nearest"));
        // Not a point name: all of it is the name.
        assert_eq!(parse_focus_on("me@home").unwrap(), name("me@home"));
        assert_eq!(parse_focus_on("@origin").unwrap(), name("@origin"));
    }
}
