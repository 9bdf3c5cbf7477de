//! `dofray farm`: frames × tiles of a scene as a Slurm job array, with a
//! dependent merge job per frame (docs/farm.md).
//!
//! [`plan`] loads the scene once (its size, the memory it takes) and
//! [`Plan::write`] writes into the output folder `DIR`:
//!
//! - `render.sbatch`: a job array of `frames × tiles` tasks; task `t`
//!   (`SLURM_ARRAY_TASK_ID`, 0-based) renders frame `first + t / tiles`,
//!   tile `t % tiles` (`--tile I/N`, 0-based) to
//!   `DIR/tiles/STEM_FFFF.tile_II-of-NN.exr`, skipping a tile whose file
//!   exists (writes are atomic: a temporary file renamed at the end, so an
//!   existing file is a complete one); `--requeue`; logs in
//!   `DIR/logs/%A_%a.out`.
//! - `merge.sbatch FRAME`: merges that frame's tiles into
//!   `DIR/frames/STEM_FFFF.exr` (or `.png`), skipping a frame already
//!   merged.
//! - `submit.sh`: submits `render.sbatch`, then one `merge.sbatch F` per
//!   frame with `--dependency=afterok:JOB_a:JOB_b:…` on that frame's array
//!   elements and `--kill-on-invalid-dep=yes` (a merge whose tiles failed
//!   or were cancelled is removed, not left pending); prints
//!   `render JOBID` and `merge FRAME JOBID` lines.
//!
//! Resubmitting (`bash DIR/submit.sh` again) renders only the missing
//! tiles and merges only the missing frames.
//!
//! Before the scripts are written, [`Plan::fit_to_partition`] fits the
//! request to what the partition's nodes offer ([`partition`], from
//! `sinfo`): jobs that no node can run would wait forever.

pub mod partition;

use super::{Error, UsageError, load_scene_frame};
use crate::render::PixelAcc;
use crate::render::aov::Aov;
use crate::render::window::tile;
use crate::scene::build::Overrides;
use partition::{Sinfo, TimeLimit};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// What `dofray farm` was asked for: its arguments, but for what it does
/// with the plan ([`FarmCommand`]).
#[derive(Clone, Debug, clap::Args)]
pub struct FarmArgs {
    /// The scene file (TOML); its settings are the renders' (no flags are
    /// passed on).
    pub scene: PathBuf,
    // `None`: every frame of the scene's `[animation]` (frame 0 of a still).
    /// Frames A-B (inclusive) or K [default: 0].
    #[arg(long, value_name = "A-B")]
    pub frames: Option<String>,
    /// Tiles per frame (--tile I/N of each task, the grid closest to square
    /// tiles).
    #[arg(long, default_value_t = 1)]
    pub tiles: u32,
    /// The folder for the scripts, tiles/, frames/ and logs/ (a shared
    /// filesystem on a cluster).
    #[arg(long)]
    pub out: PathBuf,
    // `None`: `DEFAULT_CPUS`, lowered to the partition's largest node.
    /// CPUs per task (--cpus-per-task; the renders' --threads) [default:
    /// 4, or fewer when no node of the partition has 4 (sinfo)]; more
    /// than a node has is refused by --submit.
    #[arg(long)]
    pub cpus: Option<u32>,
    // `None`: the estimate (`Plan::mem_mib`).
    /// Memory per task, MiB [default: estimated from the scene, see
    /// docs/farm.md].
    #[arg(long = "mem", value_name = "MIB")]
    pub mem_mib: Option<u64>,
    /// Slurm partition (#SBATCH --partition).
    #[arg(long)]
    pub partition: Option<String>,
    /// Slurm account (#SBATCH --account).
    #[arg(long)]
    pub account: Option<String>,
    /// Time limit per task (#SBATCH --time), e.g. 02:00:00 or 1-00:00:00;
    /// more than the partition's limit is refused by --submit.
    #[arg(long)]
    pub time: Option<String>,
    /// The dofray binary the tasks run [default: this executable].
    #[arg(long, value_name = "PATH")]
    pub dofray: Option<PathBuf>,
    /// Merge the frames to PNG instead of EXR.
    #[arg(long)]
    pub png: bool,
    /// Denoise each merged frame (`dofray merge --denoise`; the tiles
    /// carry the guides, and no tile is denoised on its own).
    #[arg(long)]
    pub denoise: bool,
}

/// The arguments of `dofray farm`: the request, and what to do with the
/// plan.
#[derive(Clone, Debug, clap::Args)]
pub struct FarmCommand {
    #[command(flatten)]
    pub args: FarmArgs,
    /// Submit with sbatch (DIR/submit.sh) and print the job ids.
    #[arg(long, conflicts_with = "dry_run")]
    pub submit: bool,
    /// Print the render commands, then the merge commands, one per line
    /// (for GNU parallel or xargs); write nothing.
    #[arg(long)]
    pub dry_run: bool,
}

/// What `dofray farm` reports on the way; the binary prints it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Event<'a> {
    /// A line for standard output.
    Out(&'a str),
    /// Text for standard output, as is (its lines end in a newline).
    Text(&'a str),
    /// A line for standard error.
    Err(&'a str),
}

/// `dofray farm`: plans the run, fits it to the partition, then prints
/// the commands (`--dry-run`), or writes the scripts and says what they
/// hold (and, with `--submit`, submits them and prints the job ids).
pub fn run(cmd: FarmCommand, on: &mut dyn FnMut(Event)) -> Result<(), Error> {
    let mode = match (cmd.submit, cmd.dry_run) {
        (true, _) => Mode::Submit,
        (false, true) => Mode::DryRun,
        (false, false) => Mode::Write,
    };
    let mut plan = plan(cmd.args)?;
    for line in plan.fit_to_partition(mode, partition::query())? {
        on(Event::Err(&line));
    }
    if mode == Mode::DryRun {
        on(Event::Text(&plan.dry_run()));
        return Ok(());
    }
    for p in plan.write()? {
        on(Event::Out(&format!("wrote {}", p.display())));
    }
    on(Event::Out(&format!(
        "{} tasks ({} frames x {} tiles), {} CPUs and {} MiB each ({})",
        plan.tasks(),
        plan.frames(),
        plan.args.tiles,
        plan.cpus,
        plan.mem_mib,
        plan.mem_note
    )));
    match mode {
        Mode::Submit => on(Event::Text(&plan.submit()?)),
        Mode::Write | Mode::DryRun => on(Event::Out(&format!(
            "submit with: bash {}",
            plan.out.join("submit.sh").display()
        ))),
    }
    Ok(())
}

/// A farm run, planned.
#[derive(Clone, Debug)]
pub struct Plan {
    pub args: FarmArgs,
    /// The scene and binary as absolute paths.
    pub scene: PathBuf,
    pub dofray: PathBuf,
    pub out: PathBuf,
    pub first: u32,
    pub last: u32,
    /// CPUs per task: `--cpus`, or [`DEFAULT_CPUS`] fitted to the
    /// partition ([`Plan::fit_to_partition`]).
    pub cpus: u32,
    /// `--time`, parsed.
    pub time: Option<TimeLimit>,
    /// Memory per task, MiB (estimate or `--mem`).
    pub mem_mib: u64,
    /// How the estimate was made, one line.
    pub mem_note: String,
    /// Memory of a merge job, MiB: the tiles and the full image in memory,
    /// and its encoding: `3 · W · H · (12 + 4 · AOV channels) B +
    /// 2 · BASE_MIB`.
    pub merge_mem_mib: u64,
    /// Whether the scene has `[animation]` (the renders then take
    /// `--frame F`).
    pub animated: bool,
}

/// Memory of the process besides the scene and the image buffers, MiB
/// (binary, thread stacks, allocator slack; measured: docs/farm.md).
pub const BASE_MIB: u64 = 64;

/// CPUs per task when `--cpus` is not given (and the partition's nodes
/// have that many).
pub const DEFAULT_CPUS: u32 = 4;

/// What the farm command does with its plan: decides how a request that
/// the partition cannot run is handled ([`Plan::fit_to_partition`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Mode {
    /// Write the scripts (warn about what cannot run).
    Write,
    /// Write and submit them (refuse what cannot run, exit code 2).
    Submit,
    /// Print the commands (report the partition, change nothing).
    DryRun,
}

/// Parses `A-B` or `K` (frames, inclusive, 0-based).
pub fn parse_frames(s: &str) -> Result<(u32, u32), UsageError> {
    let bad = || {
        UsageError::Farm(format!(
            "--frames '{s}' is not A-B or K (frame numbers, inclusive)"
        ))
    };
    let (a, b) = match s.split_once('-') {
        Some((a, b)) => (a.trim(), b.trim()),
        None => (s.trim(), s.trim()),
    };
    let (a, b): (u32, u32) = (a.parse().map_err(|_| bad())?, b.parse().map_err(|_| bad())?);
    if b < a {
        return Err(UsageError::Farm(format!(
            "--frames {s}: the last frame is before the first"
        )));
    }
    Ok((a, b))
}

/// Checks the arguments and loads the scene: its size and the tile grid,
/// the frames (a scene without animation has frame 0 only) and the memory
/// estimate:
///
/// `mem = 2.5 · scene + 1.5 · buffers + BASE_MIB`, where `scene` is the built
/// scene's bytes (meshes, BVH, decoded texture images) and `buffers` is,
/// for the largest tile (grown by the adaptive margin), the running sums
/// (`size_of::<PixelAcc>()` = 56 B per pixel, twice with the `focus` AOV)
/// plus the output image and its EXR encoding (2 × 12 B per pixel, and
/// 2 × 4 B per AOV channel).
pub fn plan(args: FarmArgs) -> Result<Plan, Error> {
    let bad = |m: String| Error::Usage(UsageError::Farm(m));
    if args.tiles == 0 {
        return Err(bad("--tiles must be at least 1".into()));
    }
    if args.cpus == Some(0) {
        return Err(bad("--cpus must be at least 1".into()));
    }
    let time = args.time.as_deref().map(parse_time_flag).transpose()?;
    let frames = crate::scene::build::animation_frames_of_file(&args.scene)?;
    // Load frame 0 (an invalid [animation] frames count is named here).
    let loaded = load_scene_frame(Some(&args.scene), &Overrides::default(), None)?;
    let animated = frames.map(|n| n.max(1) as u32);
    let count = animated.unwrap_or(1);
    let (first, last) = match &args.frames {
        Some(f) => parse_frames(f)?,
        None => (0, count - 1),
    };
    if last >= count {
        return Err(bad(match animated {
            Some(n) => format!(
                "--frames {first}-{last}: '{}' has {n} frames (0 to {}, [animation] frames)",
                args.scene.display(),
                n - 1
            ),
            None => format!(
                "--frames {first}-{last}: '{}' has no [animation]: it is a still, frame 0 only",
                args.scene.display()
            ),
        }));
    }
    let s = &loaded.settings;
    let mut largest = 0usize;
    for i in 0..args.tiles {
        let w = tile(i, args.tiles, s.width, s.height).ok_or_else(|| {
            bad(format!(
                "--tiles {}: a {}x{} image cannot be cut into {} non-empty tiles",
                args.tiles, s.width, s.height, args.tiles
            ))
        })?;
        let mut t = s.clone();
        t.crop = Some(w);
        largest = largest.max(t.render_window().pixels());
    }
    let sums = std::mem::size_of::<PixelAcc>() * if s.aovs.contains(&Aov::Focus) { 2 } else { 1 };
    let channels: usize = s.aovs.iter().map(|a| a.channels().len()).sum();
    let per_pixel = sums + 2 * 12 + 2 * 4 * channels;
    let scene_bytes = loaded.scene.primitives.stats().bytes as u64
        + loaded
            .scene
            .textures
            .iter()
            .map(|t| t.image_bytes() as u64)
            .sum::<u64>();
    let buffers = (largest * per_pixel) as u64;
    let full = u64::from(s.width) * u64::from(s.height);
    let merge_mem_mib = 3 * full * (12 + 4 * channels as u64) / (1 << 20) + 2 * BASE_MIB;
    let estimate = (scene_bytes * 5 / 2 + buffers * 3 / 2) / (1 << 20) + BASE_MIB;
    let mem_note = format!(
        "2.5 x {:.1} MiB scene + 1.5 x {:.1} MiB buffers ({largest} px x {per_pixel} B) + {BASE_MIB} MiB",
        scene_bytes as f64 / (1 << 20) as f64,
        buffers as f64 / (1 << 20) as f64
    );
    let abs = |p: &Path| std::path::absolute(p).unwrap_or_else(|_| p.to_path_buf());
    let dofray = match &args.dofray {
        Some(p) => abs(p),
        None => std::env::current_exe().map_err(|e| {
            bad(format!(
                "cannot find the running dofray executable ({e}); give --dofray PATH"
            ))
        })?,
    };
    Ok(Plan {
        scene: abs(&args.scene),
        dofray,
        out: abs(&args.out),
        first,
        last,
        cpus: args.cpus.unwrap_or(DEFAULT_CPUS),
        time,
        mem_mib: args.mem_mib.unwrap_or(estimate),
        mem_note,
        merge_mem_mib,
        animated: animated.is_some(),
        args,
    })
}

/// Parses `--time` (a Slurm time: `MINUTES`, `MM:SS`, `HH:MM:SS`, `D-HH`,
/// `D-HH:MM`, `D-HH:MM:SS`, `UNLIMITED`).
fn parse_time_flag(t: &str) -> Result<TimeLimit, Error> {
    partition::parse_time(t).ok_or_else(|| {
        Error::Usage(UsageError::Farm(format!(
            "--time '{t}' is not a Slurm time (MINUTES, MM:SS, HH:MM:SS, D-HH, D-HH:MM, D-HH:MM:SS or UNLIMITED)"
        )))
    })
}

/// Single-quotes `s` for the shell.
fn sh(s: &Path) -> String {
    format!("'{}'", s.display().to_string().replace('\'', r"'\''"))
}

impl Plan {
    /// Frames in the run.
    pub fn frames(&self) -> u32 {
        self.last - self.first + 1
    }

    /// Array tasks: frames × tiles.
    pub fn tasks(&self) -> u32 {
        self.frames() * self.args.tiles
    }

    fn stem(&self) -> String {
        self.scene
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_else(|| "scene".into())
    }

    /// Digits of tile numbers in file names.
    fn tile_digits(&self) -> usize {
        (self.args.tiles - 1).to_string().len().max(2)
    }

    /// The tile file of frame `f`, tile `i`.
    pub fn tile_path(&self, f: u32, i: u32) -> PathBuf {
        let d = self.tile_digits();
        self.out.join("tiles").join(format!(
            "{}_{f:04}.tile_{i:0d$}-of-{:0d$}.exr",
            self.stem(),
            self.args.tiles
        ))
    }

    /// The merged file of frame `f`.
    pub fn frame_path(&self, f: u32) -> PathBuf {
        let ext = if self.args.png { "png" } else { "exr" };
        self.out
            .join("frames")
            .join(format!("{}_{f:04}.{ext}", self.stem()))
    }

    /// The flag selecting frame `f` of the scene (none for a still).
    fn frame_flag(&self, f: u32) -> String {
        if self.animated {
            format!(" --frame {f}")
        } else {
            String::new()
        }
    }

    /// `dofray render` of frame `f`, tile `i` (with `--denoise`: a tile
    /// is not denoised on its own, but carries the guides for the merge).
    pub fn render_command(&self, f: u32, i: u32) -> String {
        format!(
            "{} render {}{}{} --tile {i}/{} --threads {} -q -o {}",
            sh(&self.dofray),
            sh(&self.scene),
            self.frame_flag(f),
            self.denoise_flag(),
            self.args.tiles,
            self.cpus,
            sh(&self.tile_path(f, i))
        )
    }

    /// `dofray merge` of frame `f`.
    pub fn merge_command(&self, f: u32) -> String {
        let tiles: Vec<String> = (0..self.args.tiles)
            .map(|i| sh(&self.tile_path(f, i)))
            .collect();
        format!(
            "{} merge {}{} -q -o {}",
            sh(&self.dofray),
            tiles.join(" "),
            self.denoise_flag(),
            sh(&self.frame_path(f))
        )
    }

    /// `--dry-run`: every render command, one per line, then every merge
    /// command (run the merges after all renders).
    pub fn dry_run(&self) -> String {
        let mut s = String::new();
        for f in self.first..=self.last {
            for i in 0..self.args.tiles {
                let _ = writeln!(s, "{}", self.render_command(f, i));
            }
        }
        for f in self.first..=self.last {
            let _ = writeln!(s, "{}", self.merge_command(f));
        }
        s
    }

    /// The `#SBATCH` lines; `log` is the log file name in `DIR/logs`.
    fn sbatch_header(&self, name: &str, cpus: u32, mem_mib: u64, log: &str) -> String {
        let mut h = format!(
            "#!/bin/bash\n#SBATCH --job-name={name}\n#SBATCH --cpus-per-task={cpus}\n#SBATCH --mem={mem_mib}M\n#SBATCH --requeue\n#SBATCH --output={}/logs/{log}\n",
            self.out.display()
        );
        for (flag, v) in [
            ("partition", &self.args.partition),
            ("account", &self.args.account),
            ("time", &self.args.time),
        ] {
            if let Some(v) = v {
                let _ = writeln!(h, "#SBATCH --{flag}={v}");
            }
        }
        h
    }

    /// `render.sbatch` (see the module docs).
    pub fn render_script(&self) -> String {
        let mut s = self.sbatch_header(
            &format!("dofray-{}", self.stem()),
            self.cpus,
            self.mem_mib,
            "%A_%a.out",
        );
        let _ = writeln!(s, "#SBATCH --array=0-{}", self.tasks() - 1);
        let _ = write!(
            s,
            r#"# Written by dofray farm: {tasks} tasks = {frames} frames ({first}-{last}) x {tiles} tiles.
# Memory: {note}.
set -euo pipefail
task=${{SLURM_ARRAY_TASK_ID:?run this script with sbatch (a job array)}}
frame=$(( {first} + task / {tiles} ))
tile=$(( task % {tiles} ))
out=$(printf '{tiles_dir}/{stem}_%04d.tile_%0{d}d-of-{ntiles}.exr' "$frame" "$tile")
if [ -e "$out" ]; then
    echo "skip: $out exists (written atomically, so complete)"
    exit 0
fi
exec {dofray} render {scene}{frame_flag}{denoise} --tile "$tile/{tiles}" --threads "${{SLURM_CPUS_PER_TASK:-{cpus}}}" -q -o "$out"
"#,
            tasks = self.tasks(),
            frames = self.frames(),
            denoise = self.denoise_flag(),
            first = self.first,
            last = self.last,
            tiles = self.args.tiles,
            note = self.mem_note,
            tiles_dir = self.out.join("tiles").display(),
            stem = self.stem(),
            d = self.tile_digits(),
            ntiles = format_args!("{:0w$}", self.args.tiles, w = self.tile_digits()),
            dofray = sh(&self.dofray),
            scene = sh(&self.scene),
            frame_flag = if self.animated {
                r#" --frame "$frame""#
            } else {
                ""
            },
            cpus = self.cpus,
        );
        s
    }

    /// `merge.sbatch FRAME` (see the module docs).
    pub fn merge_script(&self) -> String {
        let mut s = self.sbatch_header(
            &format!("dofray-merge-{}", self.stem()),
            1,
            self.merge_mem_mib,
            "merge_%j.out",
        );
        let ext = if self.args.png { "png" } else { "exr" };
        let _ = write!(
            s,
            r#"# Written by dofray farm: merges the {tiles} tiles of frame $1.
set -euo pipefail
frame=${{1:?usage: sbatch merge.sbatch FRAME}}
out=$(printf '{frames_dir}/{stem}_%04d.{ext}' "$frame")
if [ -e "$out" ]; then
    echo "skip: $out exists"
    exit 0
fi
tiles=()
for ((i = 0; i < {tiles}; i++)); do
    tiles+=("$(printf '{tiles_dir}/{stem}_%04d.tile_%0{d}d-of-{ntiles}.exr' "$frame" "$i")")
done
exec {dofray} merge "${{tiles[@]}}"{denoise} -q -o "$out"
"#,
            tiles = self.args.tiles,
            frames_dir = self.out.join("frames").display(),
            tiles_dir = self.out.join("tiles").display(),
            stem = self.stem(),
            d = self.tile_digits(),
            ntiles = format_args!("{:0w$}", self.args.tiles, w = self.tile_digits()),
            dofray = sh(&self.dofray),
            denoise = self.denoise_flag(),
        );
        s
    }

    /// ` --denoise` for the merges when asked, else nothing.
    fn denoise_flag(&self) -> &'static str {
        if self.args.denoise { " --denoise" } else { "" }
    }

    /// `submit.sh` (see the module docs).
    pub fn submit_script(&self) -> String {
        format!(
            r#"#!/bin/bash
# Written by dofray farm: submits the render array, then one merge job per
# frame that waits for that frame's {tiles} array elements. Run it again to
# finish an interrupted set: done tiles and frames are skipped.
set -euo pipefail
cd {out}
mkdir -p logs tiles frames
jid=$(sbatch --parsable render.sbatch)
jid=${{jid%%;*}}
echo "render $jid"
for ((f = {first}; f <= {last}; f++)); do
    dep="afterok"
    for ((i = 0; i < {tiles}; i++)); do
        dep="$dep:${{jid}}_$(( (f - {first}) * {tiles} + i ))"
    done
    mid=$(sbatch --parsable --dependency="$dep" --kill-on-invalid-dep=yes merge.sbatch "$f")
    echo "merge $f ${{mid%%;*}}"
done
"#,
            out = sh(&self.out),
            first = self.first,
            last = self.last,
            tiles = self.args.tiles,
        )
    }

    /// Writes the three scripts into the output folder (creating it and its
    /// `logs/`, `tiles/`, `frames/`), each atomically; returns their paths.
    pub fn write(&self) -> Result<Vec<PathBuf>, Error> {
        let fail = |p: &Path, e: String| {
            Error::Write(crate::io::ImageError::Write {
                path: p.to_path_buf(),
                message: e,
            })
        };
        for sub in ["", "logs", "tiles", "frames"] {
            let d = self.out.join(sub);
            std::fs::create_dir_all(&d).map_err(|e| fail(&d, e.to_string()))?;
        }
        let mut written = Vec::new();
        for (name, text) in [
            ("render.sbatch", self.render_script()),
            ("merge.sbatch", self.merge_script()),
            ("submit.sh", self.submit_script()),
        ] {
            let p = self.out.join(name);
            crate::io::atomic::write_atomic(&p, |w| {
                use std::io::Write;
                w.write_all(text.as_bytes())
            })
            .map_err(|e| fail(&p, e.to_string()))?;
            written.push(p);
        }
        Ok(written)
    }

    /// Fits the request to the partition (`--partition`, or the default
    /// one) as `sinfo` (from [`partition::query`]) describes it: the
    /// default CPU count is lowered to the largest node's ([`Mode::DryRun`]
    /// only reports it), and what no node can run (CPUs, memory, time) is
    /// refused with [`Mode::Submit`] (exit code 2, before anything is
    /// written) and warned about otherwise. Without `sinfo` nothing is
    /// checked. Returns the lines to print (standard error).
    pub fn fit_to_partition(&mut self, mode: Mode, sinfo: Sinfo) -> Result<Vec<String>, Error> {
        let mut lines = Vec::new();
        let Some(p) = self.partition_of(mode, sinfo, &mut lines)? else {
            return Ok(lines);
        };
        let fit = partition::fit(&p, &self.ask());
        if mode == Mode::Submit && !fit.problems.is_empty() {
            return Err(Error::Usage(UsageError::Farm(format!(
                "no node of partition '{}' can run these jobs (Slurm would leave them pending forever): {}; nothing submitted",
                p.name,
                fit.problems.join("; ")
            ))));
        }
        lines.extend(self.apply_fit(mode, &p, fit));
        Ok(lines)
    }

    /// The partition of the run in `sinfo`'s output; `None` (with a
    /// warning in `lines` when sinfo failed or does not list it) when it
    /// cannot be checked; not listed is an error with [`Mode::Submit`].
    fn partition_of(
        &self,
        mode: Mode,
        sinfo: Sinfo,
        lines: &mut Vec<String>,
    ) -> Result<Option<partition::Partition>, Error> {
        let text = match sinfo {
            Sinfo::Missing => return Ok(None),
            Sinfo::Failed(e) => {
                lines.push(format!(
                    "warning: the partition's limits are not checked: sinfo failed ({e})"
                ));
                return Ok(None);
            }
            Sinfo::Output(t) => t,
        };
        match partition::parse_sinfo(&text, self.args.partition.as_deref()) {
            Ok(p) => Ok(Some(p)),
            Err(e) if mode == Mode::Submit => Err(Error::Usage(UsageError::Farm(format!(
                "{e}; nothing submitted"
            )))),
            Err(e) => {
                lines.push(format!("warning: {e}; the jobs' limits are not checked"));
                Ok(None)
            }
        }
    }

    /// What the partition's limits ask of the jobs.
    fn ask(&self) -> partition::Ask {
        partition::Ask {
            cpus: self.args.cpus,
            mem_mib: self.mem_mib,
            mem_given: self.args.mem_mib.is_some(),
            merge_mem_mib: self.merge_mem_mib,
            time: self.args.time.clone().zip(self.time),
        }
    }

    /// Takes the fitted CPU count (not in a dry run) and words the notes
    /// and problems for `mode`.
    fn apply_fit(
        &mut self,
        mode: Mode,
        p: &partition::Partition,
        fit: partition::Fit,
    ) -> Vec<String> {
        let mut lines = Vec::new();
        if mode == Mode::DryRun {
            lines.push(partition::summary(p));
            lines.extend(
                fit.notes
                    .iter()
                    .map(|n| format!("slurm: with --submit, {n}")),
            );
            lines.extend(
                fit.problems
                    .iter()
                    .map(|n| format!("slurm: --submit would refuse: {n}")),
            );
            return lines;
        }
        self.cpus = fit.cpus;
        lines.extend(fit.notes.iter().map(|n| format!("note: {n}")));
        lines.extend(fit.problems.iter().map(|n| {
            format!("warning: {n}: no node can run these jobs as written (--submit refuses them)")
        }));
        lines
    }

    /// `--submit`: runs `bash DIR/submit.sh` and returns what it printed
    /// (the job ids). A failure (exit code 1) when sbatch is missing or
    /// refuses the jobs.
    pub fn submit(&self) -> Result<String, Error> {
        let script = self.out.join("submit.sh");
        let out = std::process::Command::new("bash")
            .arg(&script)
            .output()
            .map_err(|e| Error::Farm(format!("cannot run bash {}: {e}", script.display())))?;
        let stdout = String::from_utf8_lossy(&out.stdout).into_owned();
        if !out.status.success() {
            return Err(Error::Farm(format!(
                "{} failed ({}): {}{}",
                script.display(),
                out.status,
                stdout,
                String::from_utf8_lossy(&out.stderr)
            )));
        }
        Ok(stdout)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A plan of frames 0-1 × 4 tiles of `/s/shot.toml` into `/o`,
    /// without loading a scene.
    fn plan_of(cpus: Option<u32>, denoise: bool) -> Plan {
        let args = FarmArgs {
            scene: "/s/shot.toml".into(),
            frames: None,
            tiles: 4,
            out: "/o".into(),
            cpus,
            mem_mib: None,
            partition: None,
            account: None,
            time: None,
            dofray: None,
            png: false,
            denoise,
        };
        Plan {
            scene: args.scene.clone(),
            dofray: "/bin/dofray".into(),
            out: args.out.clone(),
            first: 0,
            last: 1,
            cpus: cpus.unwrap_or(DEFAULT_CPUS),
            time: None,
            mem_mib: 100,
            mem_note: "test".into(),
            merge_mem_mib: 150,
            animated: true,
            args,
        }
    }

    #[test]
    fn denoise_puts_merge_denoise_in_the_merge_job_and_nowhere_else() {
        let plain = plan_of(None, false);
        let m = plain.merge_script();
        assert!(
            m.contains(r#"exec '/bin/dofray' merge "${tiles[@]}" -q -o "$out""#),
            "{m}"
        );
        assert!(!m.contains("--denoise"), "{m}");
        let d = plan_of(None, true);
        let m = d.merge_script();
        assert!(
            m.contains(r#"exec '/bin/dofray' merge "${tiles[@]}" --denoise -q -o "$out""#),
            "{m}"
        );
        assert!(
            d.merge_command(1)
                .contains(".tile_03-of-04.exr' --denoise -q -o '/o/frames/shot_0001.exr'")
        );
        // The tiles render with --denoise: not denoised one by one (a
        // region never is), but with the guides the merge needs.
        assert!(d.render_script().contains(r#"--denoise --tile "$tile/4""#));
        assert!(d.render_command(0, 0).contains("--denoise --tile 0/4"));
        assert!(!plain.render_script().contains("--denoise"));
    }

    const ONE_NODE: &str = "ci*|vm|2|21692|infinite\n";

    #[test]
    fn the_default_cpus_are_fitted_in_the_scripts_and_dry_run_only_reports() {
        let mut p = plan_of(None, false);
        let lines = p
            .fit_to_partition(Mode::Submit, Sinfo::Output(ONE_NODE.into()))
            .unwrap();
        assert_eq!(p.cpus, 2);
        assert_eq!(lines.len(), 1, "{lines:?}");
        assert!(
            lines[0].starts_with("note: --cpus: 2 per task"),
            "{lines:?}"
        );
        let r = p.render_script();
        assert!(r.contains("#SBATCH --cpus-per-task=2\n"), "{r}");
        assert!(
            r.contains(r#"--threads "${SLURM_CPUS_PER_TASK:-2}""#),
            "{r}"
        );
        let mut d = plan_of(None, false);
        let lines = d
            .fit_to_partition(Mode::DryRun, Sinfo::Output(ONE_NODE.into()))
            .unwrap();
        assert_eq!(d.cpus, 4, "a dry run's commands are not Slurm's");
        assert!(lines[0].contains("partition 'ci' (default)"), "{lines:?}");
        assert!(lines[1].contains("with --submit, --cpus: 2"), "{lines:?}");
        // No sinfo: today's behaviour, nothing said.
        let mut n = plan_of(None, false);
        assert!(
            n.fit_to_partition(Mode::Submit, Sinfo::Missing)
                .unwrap()
                .is_empty()
        );
        assert_eq!(n.cpus, 4);
        let w = n
            .fit_to_partition(Mode::Submit, Sinfo::Failed("exit 1: down".into()))
            .unwrap();
        assert!(
            w[0].contains("not checked") && w[0].contains("down"),
            "{w:?}"
        );
    }

    #[test]
    fn submit_refuses_what_no_node_can_run_and_write_warns() {
        let mut p = plan_of(Some(64), false);
        let e = p
            .fit_to_partition(Mode::Submit, Sinfo::Output(ONE_NODE.into()))
            .unwrap_err();
        assert_eq!(e.exit_code(), super::super::EXIT_BAD_INPUT);
        let e = e.to_string();
        assert!(
            e.contains("partition 'ci'")
                && e.contains("--cpus 64: the largest node of partition 'ci' has 2 CPUs")
                && e.contains("nothing submitted"),
            "{e}"
        );
        let w = p
            .fit_to_partition(Mode::Write, Sinfo::Output(ONE_NODE.into()))
            .unwrap();
        assert!(
            w[0].starts_with("warning: --cpus 64") && w[0].contains("--submit refuses"),
            "{w:?}"
        );
        assert_eq!(p.cpus, 64, "an explicit --cpus is kept");
        // An unknown partition: refused by --submit, warned otherwise.
        p.args.partition = Some("gpu".into());
        let e = p
            .fit_to_partition(Mode::Submit, Sinfo::Output(ONE_NODE.into()))
            .unwrap_err()
            .to_string();
        assert!(e.contains("'gpu'") && e.contains("sinfo lists: ci"), "{e}");
        let w = p
            .fit_to_partition(Mode::Write, Sinfo::Output(ONE_NODE.into()))
            .unwrap();
        assert!(
            w[0].contains("'gpu'") && w[0].contains("not checked"),
            "{w:?}"
        );
    }

    #[test]
    fn a_bad_time_is_refused_naming_the_formats() {
        let e = parse_time_flag("2h").unwrap_err();
        assert_eq!(e.exit_code(), super::super::EXIT_BAD_INPUT);
        assert!(e.to_string().contains("--time '2h'") && e.to_string().contains("D-HH:MM:SS"));
        assert_eq!(
            parse_time_flag("1-00:00:00").unwrap(),
            TimeLimit::Seconds(86_400)
        );
    }
}
