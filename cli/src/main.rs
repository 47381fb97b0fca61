//! The `dragonpath` command-line tool: `bake`, `info`, `plan`, `bench`, `demo`, `train-head`,
//! `predict`. A workspace member of its own, so the plugin a game links (the root crate) carries
//! none of clap, indicatif or the figure code.

#![recursion_limit = "256"]

mod bench;
mod demo;
mod eval;
mod figures;
mod live;
mod predict;
mod report;
mod situations;
mod stream_bench;

use clap::{Args, Parser, Subcommand};
use dragonpath::bake::import::{self, LabelRules};
use dragonpath::bake::procedural::{self, Preset};
use dragonpath::bake::{BakeParams, TriangleSoup, bake, virtual_objects};
use dragonpath::plan::{BelowFloor, Mode, Plan, PlanParams, PlanRequest, StoryStep, UserPose};
use dragonpath::scene::{Scene, SceneInfo};
use glam::{Mat4, Vec3};
use indicatif::{ProgressBar, ProgressStyle};
use std::io::IsTerminal;
use std::path::PathBuf;
use std::time::Instant;

#[derive(Parser)]
#[command(
    name = "dragonpath",
    version,
    about = "User-centred flying-creature paths for outdoor AR"
)]
struct Cli {
    #[command(subcommand)]
    cmd: Cmd,
}

#[derive(Subcommand)]
enum Cmd {
    /// Voxelize a scene source into a .dpscene file.
    Bake(Box<BakeArgs>),
    /// Describe a .dpscene file (or a part of a bake split by region).
    Info {
        /// The scene file.
        file: PathBuf,
        /// List every region of a scene stored by region: its cube, leaves, triangles, block
        /// bytes and checksum.
        #[arg(long)]
        regions: bool,
        /// Machine-readable output.
        #[arg(long)]
        json: bool,
    },
    /// Join the parts of a bake split by region (`bake --region I/N`) into the scene a single
    /// bake makes, bit for bit.
    Merge {
        /// The part files, in any order: each of the N parts once.
        #[arg(required = true)]
        parts: Vec<PathBuf>,
        /// Output .dpscene file.
        #[arg(long)]
        out: PathBuf,
        /// Machine-readable output.
        #[arg(long)]
        json: bool,
    },
    /// Plan a story on a baked scene.
    Plan(PlanArgs),
    /// Time cold plans and warm replans on a procedural scene; with --model, the predictor's
    /// images/s against a bare ONNX Runtime session instead.
    Bench {
        /// Procedural scene: small, campus or city.
        #[arg(long, default_value = "campus")]
        preset: Preset,
        /// A scene file to bench instead of a preset.
        #[arg(long, conflicts_with = "preset")]
        scene: Option<PathBuf>,
        /// Plans to time (each followed by a replan), or predictor rounds.
        #[arg(long, default_value_t = 30)]
        runs: usize,
        /// Frames of the simulated engine loop (one request_replan and one poll each).
        #[arg(long, default_value_t = 10_000)]
        frames: usize,
        /// Frame rate of the simulated engine loop, Hz.
        #[arg(long, default_value_t = 60.0)]
        hz: f64,
        /// ONNX model to benchmark (contract a, or b with --head).
        #[arg(long)]
        model: Option<PathBuf>,
        /// Head file for a backbone --model.
        #[arg(long, requires = "model")]
        head: Option<PathBuf>,
        /// ONNX Runtime library (default: $ORT_DYLIB_PATH).
        #[arg(long, requires = "model")]
        ort_lib: Option<PathBuf>,
        /// Images per model run.
        #[arg(long, default_value_t = 64, requires = "model")]
        batch: usize,
        /// Time a live world's updates instead: mesh chunks of the campus (first arrival and
        /// noisy re-sends) and obstacle changes.
        #[arg(long, conflicts_with = "model")]
        live: bool,
        /// Stream the --preset scene stored by region along a walk instead: memory, region
        /// loads, snapshots and replans every second of the walk.
        #[arg(long, conflicts_with_all = ["model", "live", "scene"])]
        stream: bool,
        /// --stream: walk length, metres.
        #[arg(long, default_value_t = 2000.0)]
        walk_m: f32,
        /// --stream: walk seconds per real second (the user walks at 1.5 m/s).
        #[arg(long, default_value_t = 8.0)]
        speedup: f32,
        /// --stream: region edge, metres.
        #[arg(long, default_value_t = 64.0)]
        region_size: f32,
        /// Machine-readable output.
        #[arg(long)]
        json: bool,
    },
    /// Fit the prototype head (paper eq. 1–2) on a backbone's features of labelled images.
    TrainHead {
        /// Backbone ONNX model (contract b: image [N,3,H,W] → features [N,d]).
        #[arg(long)]
        backbone: PathBuf,
        /// Folder of labelled images: one sub-folder per action (`swim/`, or `drink+sit/`).
        #[arg(long)]
        images: PathBuf,
        /// Output head file (JSON).
        #[arg(long)]
        out: PathBuf,
        /// ONNX Runtime library (default: $ORT_DYLIB_PATH).
        #[arg(long)]
        ort_lib: Option<PathBuf>,
        /// Fine-tuning steps (full-batch Adam on the binary cross-entropy).
        #[arg(long, default_value_t = 300)]
        epochs: u32,
        /// Machine-readable output, no progress bar.
        #[arg(long)]
        json: bool,
    },
    /// Action compatibility of image files under a predictor (or a backbone + head).
    Predict {
        /// ONNX model: a full predictor (contract a) or, with --head, a backbone (contract b).
        #[arg(long)]
        model: PathBuf,
        /// Head file from `train-head`, for a backbone model.
        #[arg(long)]
        head: Option<PathBuf>,
        /// ONNX Runtime library (default: $ORT_DYLIB_PATH).
        #[arg(long)]
        ort_lib: Option<PathBuf>,
        /// PNG or JPEG images.
        #[arg(required = true)]
        images: Vec<PathBuf>,
        /// Machine-readable output.
        #[arg(long)]
        json: bool,
    },
    /// Story quality over many situations: people standing on open ground facing an open view,
    /// random 2–4-action stories, on procedural scenes, OSM extracts and scene files.
    Eval {
        /// Procedural scenes (small, campus, city), each baked for every --scene-seeds value.
        #[arg(long, value_delimiter = ',', default_value = "campus")]
        preset: Vec<Preset>,
        /// Seeds of the procedural scenes.
        #[arg(long, value_delimiter = ',', default_value = "1,2")]
        scene_seeds: Vec<u64>,
        /// OpenStreetMap .osm.pbf extracts to bake and evaluate too (repeatable).
        #[arg(long)]
        osm: Vec<PathBuf>,
        /// .dpscene files to evaluate too (repeatable).
        #[arg(long)]
        scene: Vec<PathBuf>,
        /// Cases per scene.
        #[arg(long, default_value_t = 20)]
        cases: usize,
        /// Seed of poses, stories and annealers.
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Skip the reference optimum (16 chains at 4× the iterations) and the 8-seed spread.
        #[arg(long)]
        no_reference: bool,
        /// Output folder (eval.json, visible-histogram.png).
        #[arg(long, default_value = "dragonpath-eval")]
        out: PathBuf,
        /// Machine-readable output.
        #[arg(long)]
        json: bool,
    },
    /// The paper's dragon stories on the built-in campus, with figures and a summary.
    Demo {
        /// Output folder.
        #[arg(long, default_value = "dragonpath-demo")]
        out: PathBuf,
        /// Seed of the procedural campus, the user poses and the annealer.
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Run every seed of a list (`1-20`, `1,4,9`) and print the per-seed table of the
        /// checked properties and their pass rates (each seed's output in `OUT/seed-N`).
        #[arg(long, value_parser = demo::parse_seeds, conflicts_with = "seed")]
        seeds: Option<demo::Seeds>,
        /// Skip the figures (the plans and summary.json are the same).
        #[arg(long)]
        no_figures: bool,
        /// Instead of the paper's scenarios: a simulated spatial-mapping session (a live
        /// world fed mesh chunks as the user walks, pedestrians, replans on its snapshots);
        /// writes live.json, live-session.png and live.html.
        #[arg(long, conflicts_with = "seeds")]
        live: bool,
        /// Seconds the user walks in the live session (simulated time).
        #[arg(long, default_value_t = 60.0, requires = "live")]
        live_seconds: f32,
        /// Machine-readable output.
        #[arg(long)]
        json: bool,
    },
}

#[derive(Args)]
struct PlanArgs {
    /// The scene file.
    scene: PathBuf,
    /// Story actions, comma-separated (e.g. sleep,sit,swim).
    #[arg(long, value_delimiter = ',', required = true)]
    story: Vec<String>,
    /// User eye position X,Y,Z (metres).
    #[arg(long, value_parser = parse_vec3, allow_hyphen_values = true)]
    user: Vec3,
    /// Heading, degrees about +Y (0 looks along −Z, 90 along −X).
    #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
    yaw: f32,
    /// Pitch, degrees up.
    #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
    pitch: f32,
    /// Creature position X,Y,Z; the path starts there.
    #[arg(long, value_parser = parse_vec3, allow_hyphen_values = true)]
    creature: Option<Vec3>,
    /// Fix an action's place: ACTION=X,Y,Z (repeatable).
    #[arg(long, value_parser = parse_fix, allow_hyphen_values = true)]
    fix: Vec<(String, Vec3)>,
    /// flying or surface.
    #[arg(long, default_value = "flying")]
    mode: String,
    /// Drop a cost term: visibility, distance, smoothness or compatibility; or traditional
    /// (repeatable; the figure-8 ablations).
    #[arg(long)]
    ablate: Vec<String>,
    /// Plain shortest paths (the paper's baseline).
    #[arg(long)]
    traditional: bool,
    /// Least compatibility of a free waypoint, in [0, 1] (0: compatibility is only a weight,
    /// as in the paper).
    #[arg(long, default_value_t = 0.5, allow_hyphen_values = true)]
    min_compatibility: f32,
    /// What happens to an action with no place at the floor within D_max: best (put it where
    /// the compatibility is within 0.05 of the best there is, flagged), drop (leave it out,
    /// listed) or fail (refuse the plan). `--ablate compatibility` turns the floor off.
    #[arg(long, default_value = "best")]
    below_floor: String,
    /// Stop annealing after this many milliseconds and take the best plan so far (flagged);
    /// what an engine's `deadline_ms` does. Default: run to convergence.
    #[arg(long, allow_hyphen_values = true)]
    deadline_ms: Option<f32>,
    /// Seed of the annealer.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Machine-readable output.
    #[arg(long)]
    json: bool,
}

fn parse_vec3(s: &str) -> Result<Vec3, String> {
    let v: Vec<f32> = s
        .split(',')
        .map(|x| x.trim().parse::<f32>().map_err(|e| format!("{x:?}: {e}")))
        .collect::<Result<_, _>>()?;
    match v.as_slice() {
        [x, y, z] if v.iter().all(|a| a.is_finite()) => Ok(Vec3::new(*x, *y, *z)),
        _ => Err("expected X,Y,Z with three finite numbers".into()),
    }
}

fn parse_fix(s: &str) -> Result<(String, Vec3), String> {
    let (a, p) = s.split_once('=').ok_or("expected ACTION=X,Y,Z")?;
    Ok((a.trim().to_string(), parse_vec3(p)?))
}

/// One ablation of the paper's figure 8: a cost term switched off, or the traditional A*.
pub struct Ablation {
    /// The `--ablate` value.
    pub name: &'static str,
    /// The figure's panel title.
    pub title: &'static str,
    /// What it changes in the parameters.
    pub apply: fn(&mut PlanParams),
}

/// The ablations, in the order of the figure's panels (after "all costs"): the `plan`
/// command's `--ablate` and `--traditional` and the demo's figure 8 both read this table.
pub const ABLATIONS: [Ablation; 5] = [
    Ablation {
        name: "visibility",
        title: "without visibility",
        // Neither the weights nor the keep-in-view constraint: visibility plays no part.
        apply: |p| {
            p.lambda_vw = 0.0;
            p.lambda_vp = 0.0;
            p.keep_in_view = false;
        },
    },
    Ablation {
        name: "distance",
        title: "without distance",
        apply: |p| p.lambda_d = 0.0,
    },
    Ablation {
        name: "smoothness",
        title: "without smoothness",
        apply: |p| p.lambda_s = 0.0,
    },
    Ablation {
        name: "traditional",
        title: "traditional A*",
        apply: |p| p.mode = Mode::Traditional,
    },
    Ablation {
        name: "compatibility",
        title: "without compatibility",
        // Neither the weight nor the floor: compatibility plays no part.
        apply: |p| {
            p.lambda_l = 0.0;
            p.min_compatibility = 0.0;
        },
    },
];

/// Applies `--ablate` names and `--traditional` to parameters.
pub fn apply_ablations(
    p: &mut PlanParams,
    ablate: &[String],
    traditional: bool,
) -> Result<(), String> {
    let traditional = traditional.then_some("traditional");
    for name in ablate.iter().map(String::as_str).chain(traditional) {
        let a = ABLATIONS.iter().find(|a| a.name == name).ok_or_else(|| {
            let names: Vec<&str> = ABLATIONS.iter().map(|a| a.name).collect();
            format!("unknown --ablate {name:?} ({})", names.join(", "))
        })?;
        (a.apply)(p);
    }
    Ok(())
}

#[derive(Args)]
struct BakeArgs {
    /// Procedural scene: small, campus or city.
    #[arg(long, group = "source")]
    preset: Option<Preset>,
    /// Seed for --preset.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// OBJ, glTF or GLB file.
    #[arg(long, group = "source")]
    mesh: Option<PathBuf>,
    /// Label mapping file for --mesh (`pattern = label` per line).
    #[arg(long)]
    labels: Option<PathBuf>,
    /// One label for every triangle of --mesh.
    #[arg(long)]
    label: Option<String>,
    /// OpenStreetMap .osm.pbf extract.
    #[arg(long, group = "source")]
    osm: Option<PathBuf>,
    /// Bake only this part of --osm: SOUTH,WEST,NORTH,EAST in degrees.
    #[arg(long, requires = "osm", value_parser = parse_bbox, allow_hyphen_values = true)]
    bbox: Option<[f64; 4]>,
    /// Bake only the square of half-side RADIUS_M metres around a point of --osm:
    /// LAT,LON,RADIUS_M.
    #[arg(long, requires = "osm", value_parser = parse_around, allow_hyphen_values = true)]
    around: Option<[f64; 3]>,
    /// Scene origin for --osm: LAT,LON[,HEIGHT] (degrees; metres above the WGS84 ellipsoid,
    /// default 0). Default: the centre of what is baked.
    #[arg(long, requires = "osm", value_parser = parse_origin, allow_hyphen_values = true)]
    origin: Option<[f64; 3]>,
    /// Elevation grid for --osm (GeoTIFF or ESRI ASCII grid in WGS84 degrees, heights in
    /// metres): the ground and everything on it follow it. Without it the ground is flat.
    #[arg(long, requires = "osm")]
    dem: Option<PathBuf>,
    /// Finest voxel edge, metres.
    #[arg(long, default_value_t = 2.0)]
    min_voxel: f32,
    /// Largest free leaf edge, metres (rounded down to --min-voxel times a power of two).
    #[arg(long, default_value_t = 32.0)]
    max_leaf: f32,
    /// Creature clearance radius, metres.
    #[arg(long, default_value_t = 1.0)]
    clearance: f32,
    /// Add a virtual pond: X,Y,Z,RADIUS (metres; Y is the ground height). Repeatable.
    #[arg(long, value_parser = parse_pond, allow_hyphen_values = true)]
    pond: Vec<[f32; 4]>,
    /// Predict compatibility with this ONNX model instead of the semantic prior: a full
    /// predictor (contract a) or, with --head, a backbone (contract b).
    #[arg(long)]
    model: Option<PathBuf>,
    /// Head file from `train-head`, for a backbone --model.
    #[arg(long, requires = "model")]
    head: Option<PathBuf>,
    /// ONNX Runtime library (default: $ORT_DYLIB_PATH).
    #[arg(long, requires = "model")]
    ort_lib: Option<PathBuf>,
    /// Location images per finest-voxel footprint of each surface leaf (1..=64).
    #[arg(long, default_value_t = 2, requires = "model")]
    images_per_voxel: u32,
    /// Images per model run.
    #[arg(long, default_value_t = 64, requires = "model")]
    batch: usize,
    /// Side of the built-in renderer's location images, pixels (0: the model's input size up
    /// to 64; at most 256).
    #[arg(long, default_value_t = 0, requires = "model",
          value_parser = clap::value_parser!(u32).range(0..=i64::from(dragonpath::bake::predict::MAX_RENDER_SIDE)))]
    render_side: u32,
    /// Store the scene by regions of about this edge, metres (rounded up to a power of two
    /// voxels; file version 3): what a streaming scene loads piece by piece, and what a bake
    /// split by region shares out.
    #[arg(long)]
    region_size: Option<f32>,
    /// Bake share I of N (1-based) of the regions only, for `dragonpath merge`: with --model,
    /// only that share's locations are predicted. Regions of --region-size (default 64 m).
    #[arg(long, value_parser = parse_share)]
    region: Option<(u32, u32)>,
    /// Output .dpscene file.
    #[arg(long)]
    out: PathBuf,
    /// Machine-readable output, no progress bar.
    #[arg(long)]
    json: bool,
}

/// `I/N` with 1 ≤ I ≤ N ≤ 65,536.
fn parse_share(s: &str) -> Result<(u32, u32), String> {
    let (i, n) = s
        .split_once('/')
        .ok_or_else(|| format!("{s:?}: expected I/N, e.g. 2/4"))?;
    let num = |x: &str| {
        x.trim()
            .parse::<u32>()
            .map_err(|e| format!("{s:?}: {x:?}: {e}"))
    };
    let (i, n) = (num(i)?, num(n)?);
    let max = dragonpath::scene::region::MAX_PARTS;
    if !(1..=max).contains(&n) || !(1..=n).contains(&i) {
        return Err(format!("{s:?}: need 1 ≤ I ≤ N ≤ {max}"));
    }
    Ok((i, n))
}

fn numbers(s: &str) -> Result<Vec<f64>, String> {
    s.split(',')
        .map(|x| {
            x.trim()
                .parse::<f64>()
                .map_err(|e| format!("{x:?}: {e}"))
                .and_then(|v| {
                    if v.is_finite() {
                        Ok(v)
                    } else {
                        Err(format!("{x:?} is not finite"))
                    }
                })
        })
        .collect()
}

fn parse_bbox(s: &str) -> Result<[f64; 4], String> {
    match numbers(s)?.as_slice() {
        &[south, west, north, east]
            if south < north
                && west < east
                && south >= -90.0
                && north <= 90.0
                && west >= -180.0
                && east <= 180.0 =>
        {
            Ok([south, west, north, east])
        }
        _ => Err("expected SOUTH,WEST,NORTH,EAST in degrees, south < north, west < east".into()),
    }
}

fn parse_around(s: &str) -> Result<[f64; 3], String> {
    match numbers(s)?.as_slice() {
        &[lat, lon, r]
            if (-90.0..=90.0).contains(&lat) && (-180.0..=180.0).contains(&lon) && r > 0.0 =>
        {
            Ok([lat, lon, r])
        }
        _ => Err("expected LAT,LON,RADIUS_M with a latitude, a longitude and a radius > 0".into()),
    }
}

fn parse_origin(s: &str) -> Result<[f64; 3], String> {
    let v = numbers(s)?;
    let (lat, lon, h) = match *v.as_slice() {
        [lat, lon] => (lat, lon, 0.0),
        [lat, lon, h] => (lat, lon, h),
        _ => return Err("expected LAT,LON or LAT,LON,HEIGHT".into()),
    };
    dragonpath::scene::GeoFrame::new(lat, lon, h).map_err(|e| e.to_string())?;
    Ok([lat, lon, h])
}

/// What an OSM import drew, cut and dropped, for `bake --json`.
fn osm_report(s: &import::osm::OsmStats) -> serde_json::Value {
    serde_json::json!({
        "buildings": s.buildings.len(),
        "building_parts": s.buildings.iter().filter(|b| b.part).count(),
        "courtyards": s.buildings.iter().map(|b| b.holes.len()).sum::<usize>(),
        "canopies": s.buildings.iter().filter(|b| b.canopy).count(),
        "outlines_replaced_by_parts": s.outlines_replaced.len(),
        "trees": s.trees.len(),
        "woods": s.woods,
        "water_areas": s.water.len(),
        "sea_m2": s.sea_area,
        "streams": s.streams,
        "lawns": s.grass.len(),
        "roads": s.roads,
        "bridges": s.bridges,
        "tunnels_left_out": s.tunnels,
        "rocks": s.rocks,
        "benches": s.benches,
        "fountains": s.fountains,
        "walls_fences_hedges": s.barriers,
        "piers": s.piers,
        "clipped": s.clipped,
        "dropped": s.dropped,
        "data_box_swne_deg": s.data_box,
        "cut_box_m": { "min_xz": s.cut[0].to_array(), "max_xz": s.cut[1].to_array() },
        "origin": s.geo,
        "attribution": "© OpenStreetMap contributors, ODbL",
    })
}

fn parse_pond(s: &str) -> Result<[f32; 4], String> {
    let v: Vec<f32> = s
        .split(',')
        .map(|x| x.trim().parse::<f32>().map_err(|e| format!("{x:?}: {e}")))
        .collect::<Result<_, _>>()?;
    match v.as_slice() {
        [x, y, z, r] if v.iter().all(|a| a.is_finite()) && *r > 0.0 => Ok([*x, *y, *z, *r]),
        _ => Err("expected X,Y,Z,RADIUS with finite numbers and RADIUS > 0".into()),
    }
}

/// Runs the CLI; returns the process exit code.
fn exit_code() -> i32 {
    let cli = Cli::parse();
    match run(cli) {
        Ok(()) => 0,
        Err(e) => {
            eprintln!("dragonpath: error: {e}");
            1
        }
    }
}

type Res<T> = Result<T, Box<dyn std::error::Error>>;

/// An error about a file, with the file's name in front, unless the message names it already
/// (I/O errors do).
fn named(path: &std::path::Path, e: impl std::fmt::Display) -> String {
    let (p, m) = (path.display().to_string(), e.to_string());
    if m.contains(&p) {
        m
    } else {
        format!("{p}: {m}")
    }
}

fn run(cli: Cli) -> Res<()> {
    match cli.cmd {
        Cmd::Bake(a) => cmd_bake(*a),
        Cmd::Plan(a) => cmd_plan(a),
        Cmd::Bench {
            model: Some(model),
            head,
            ort_lib,
            batch,
            runs,
            ..
        } => {
            let r =
                predict::bench_predictor(&model, head.as_deref(), ort_lib.as_deref(), batch, runs)?;
            println!("{}", serde_json::to_string_pretty(&r).expect("json"));
            Ok(())
        }
        Cmd::Bench {
            live: true, json, ..
        } => {
            let r = bench::live()?;
            if json {
                println!("{}", serde_json::to_string_pretty(&r).expect("json"));
            } else {
                bench::print_live(&r);
            }
            Ok(())
        }
        Cmd::Bench {
            stream: true,
            preset,
            walk_m,
            speedup,
            region_size,
            hz,
            json,
            ..
        } => {
            if !(walk_m > 0.0 && speedup > 0.0 && region_size > 0.0 && hz > 0.0) {
                return Err("--walk-m, --speedup, --region-size and --hz must be > 0".into());
            }
            let r = stream_bench::run(
                preset,
                &stream_bench::WalkOptions {
                    walk_m,
                    speed_mps: 1.5,
                    speedup,
                    region_m: region_size,
                    hz: hz as f32,
                },
            )?;
            if json {
                println!("{}", serde_json::to_string_pretty(&r).expect("json"));
            } else {
                stream_bench::print(&r);
            }
            Ok(())
        }
        Cmd::Bench {
            preset,
            scene,
            runs,
            frames,
            hz,
            json,
            ..
        } => {
            let target = match scene {
                Some(f) => bench::Target::File(f),
                None => bench::Target::Preset(preset),
            };
            if !(hz.is_finite() && hz > 0.0) {
                return Err(format!("--hz {hz}: a frame rate > 0 is needed").into());
            }
            let opt = bench::Options {
                runs: runs.max(1),
                frames: frames.max(1),
                hz,
            };
            let r = bench::run(&target, &opt)?;
            if json {
                println!("{}", serde_json::to_string_pretty(&r).expect("json"));
            } else {
                bench::print(&r);
            }
            Ok(())
        }
        Cmd::Info {
            file,
            regions,
            json,
        } => {
            let bytes =
                std::fs::read(&file).map_err(|e| format!("reading {}: {e}", file.display()))?;
            let named = |e: dragonpath::scene::SceneError| format!("{}: {e}", file.display());
            let index = dragonpath::scene::format::read_index(&bytes).map_err(named)?;
            let region_json = index.as_ref().map(|i| regions_json(i, regions));
            if let Some((i, _, _)) = index.as_ref().filter(|(i, _, _)| i.parts > 1) {
                // A part does not load as a scene: describe what it holds.
                print_part(i, bytes.len(), region_json.expect("some"), json);
                return Ok(());
            }
            let t = Instant::now();
            let scene = Scene::from_bytes(&bytes).map_err(named)?;
            let load_ms = t.elapsed().as_secs_f64() * 1e3;
            print_info(
                &scene.info(),
                bytes.len(),
                Some(load_ms),
                None,
                region_json.clone().map(|v| ("regions", v)),
                json,
            );
            if let (Some(v), false) = (region_json, json) {
                print_regions(&v);
            }
            Ok(())
        }
        Cmd::Merge { parts, out, json } => {
            let t = Instant::now();
            let files: Vec<Vec<u8>> = parts
                .iter()
                .map(|p| std::fs::read(p).map_err(|e| format!("reading {}: {e}", p.display())))
                .collect::<Result<_, _>>()?;
            let refs: Vec<&[u8]> = files.iter().map(|f| f.as_slice()).collect();
            let whole = dragonpath::scene::format::merge_parts(&refs)?;
            dragonpath::scene::format::write_atomic(&out, &whole)?;
            let ms = t.elapsed().as_secs_f64() * 1e3;
            let (index, _, _) = dragonpath::scene::format::read_index(&whole)?.expect("version 3");
            if json {
                println!(
                    "{}",
                    serde_json::json!({
                        "out": out, "parts": parts.len(), "regions": index.entries.len(),
                        "file_bytes": whole.len(), "merge_ms": ms,
                    })
                );
            } else {
                println!(
                    "merged {} parts ({} regions, {} bytes) into {} in {ms:.0} ms",
                    parts.len(),
                    index.entries.len(),
                    whole.len(),
                    out.display()
                );
            }
            Ok(())
        }
        Cmd::TrainHead {
            backbone,
            images,
            out,
            ort_lib,
            epochs,
            json,
        } => predict::train_head(
            &backbone,
            &images,
            &out,
            ort_lib.as_deref(),
            &dragonpath::bake::head::TrainParams {
                epochs,
                ..Default::default()
            },
            json,
        ),
        Cmd::Predict {
            model,
            head,
            ort_lib,
            images,
            json,
        } => predict::predict_files(&model, head.as_deref(), ort_lib.as_deref(), &images, json),
        Cmd::Eval {
            preset,
            scene_seeds,
            osm,
            scene,
            cases,
            seed,
            no_reference,
            out,
            json,
        } => {
            let opts = eval::EvalOptions {
                cases,
                seed,
                reference: !no_reference,
            };
            eval::run(&preset, &scene_seeds, osm, scene, &opts, &out, json)
        }
        Cmd::Demo {
            out,
            seed,
            live: true,
            live_seconds,
            no_figures,
            json,
            ..
        } => {
            if !(live_seconds.is_finite() && live_seconds > 0.0) {
                return Err(format!("--live-seconds must be > 0, got {live_seconds}").into());
            }
            let opts = live::LiveOptions {
                seed,
                walk_s: live_seconds,
                figures: !no_figures,
            };
            let s = live::run(&out, &opts)?;
            if json {
                println!("{}", serde_json::to_string_pretty(&s).expect("json"));
            } else {
                live::print(&s, &out);
            }
            Ok(())
        }
        Cmd::Demo {
            out,
            seeds: Some(demo::Seeds(seeds)),
            no_figures,
            json,
            ..
        } => {
            let r = demo::run_seeds(&out, &seeds, !no_figures)?;
            if json {
                println!("{}", serde_json::to_string_pretty(&r).expect("json"));
            } else {
                demo::print_seeds(&r);
            }
            Ok(())
        }
        Cmd::Demo {
            out,
            seed,
            no_figures,
            json,
            ..
        } => {
            let summary = demo::run(&out, seed, json, !no_figures)?;
            if json {
                println!("{}", serde_json::to_string_pretty(&summary).expect("json"));
            } else {
                demo::print(&summary, &out);
            }
            Ok(())
        }
    }
}

fn bake_with_bar(soup: &TriangleSoup, params: &BakeParams, quiet: bool) -> Res<Scene> {
    let bar = (!quiet && std::io::stderr().is_terminal()).then(|| {
        let b = ProgressBar::new(1000);
        b.set_style(
            ProgressStyle::with_template("baking {bar:40} {percent:>3}% {elapsed}")
                .expect("static template"),
        );
        b
    });
    let mut cb = |f: f32| {
        if let Some(b) = &bar {
            b.set_position((f * 1000.0) as u64);
        }
        true
    };
    let scene = bake(soup, params, Some(&mut cb))?;
    if let Some(b) = bar {
        b.finish_and_clear();
    }
    Ok(scene)
}

/// Options that only mean something with one source, given without it: refused, not ignored.
fn check_bake_sources(a: &BakeArgs) -> Result<(), String> {
    let needs = [
        (a.bbox.is_some(), "--bbox", a.osm.is_some(), "--osm"),
        (a.around.is_some(), "--around", a.osm.is_some(), "--osm"),
        (a.origin.is_some(), "--origin", a.osm.is_some(), "--osm"),
        (a.dem.is_some(), "--dem", a.osm.is_some(), "--osm"),
        (a.labels.is_some(), "--labels", a.mesh.is_some(), "--mesh"),
        (a.label.is_some(), "--label", a.mesh.is_some(), "--mesh"),
    ];
    for (given, name, has, source) in needs {
        if given && !has {
            return Err(format!("{name} applies to {source} only"));
        }
    }
    if a.label.is_some() && a.labels.is_some() {
        return Err(
            "--label and --labels: give one (one label for every triangle, or a mapping)".into(),
        );
    }
    Ok(())
}

fn cmd_bake(a: BakeArgs) -> Res<()> {
    check_bake_sources(&a)?;
    let t = Instant::now();
    let mut osm = None;
    let mut soup = if let Some(p) = a.preset {
        procedural::generate(p, a.seed)
    } else if let Some(m) = &a.mesh {
        let mut rules = match &a.labels {
            Some(f) => LabelRules::load(f).map_err(|e| named(f, e))?,
            None => LabelRules::default(),
        };
        rules.single = a.label.clone();
        let soup = import::import_mesh(m, &rules).map_err(|e| named(m, e))?;
        if soup.triangles.is_empty() {
            return Err(named(
                m,
                "no triangles in it (an OBJ, glTF or GLB mesh is expected)",
            )
            .into());
        }
        soup
    } else if let Some(o) = &a.osm {
        let opts = import::osm::OsmOptions {
            bbox: a.bbox,
            around: a.around,
            origin: a
                .origin
                .map(|[lat, lon, h]| dragonpath::scene::GeoFrame::new(lat, lon, h))
                .transpose()?,
            dem: a
                .dem
                .as_deref()
                .map(|d| import::dem::Dem::load(d).map_err(|e| named(d, e)))
                .transpose()?,
        };
        let (soup, stats) = import::osm::import_osm_with(o, &opts).map_err(|e| named(o, e))?;
        if !a.json {
            let (lat, lon) = stats.origin_lat_lon();
            eprintln!(
                "OSM: {} (© OpenStreetMap contributors, ODbL); origin {lat:.7}, {lon:.7}",
                stats.summary()
            );
        }
        osm = Some(osm_report(&stats));
        soup
    } else {
        return Err("give one of --preset, --mesh or --osm".into());
    };
    for [x, y, z, r] in &a.pond {
        virtual_objects::add_virtual(
            &mut soup,
            &virtual_objects::pond(Vec3::new(*x, *y, *z), *r)?,
            Mat4::IDENTITY,
        )?;
    }
    let params = BakeParams {
        min_voxel: a.min_voxel,
        max_leaf: a.max_leaf,
        clearance: a.clearance,
        ..Default::default()
    };
    let mut scene = bake_with_bar(&soup, &params, a.json)?;
    let region_size = match (a.region_size, a.region) {
        (Some(r), _) if !(r.is_finite() && r > 0.0) => {
            return Err(
                format!("--region-size must be a positive number of metres, got {r}").into(),
            );
        }
        (None, Some(_)) => Some(dragonpath::scene::region::DEFAULT_REGION_SIZE),
        (r, _) => r,
    };
    scene.set_region_size(region_size);
    // A share of a split bake: its regions' leaves, the only ones whose locations it predicts.
    let share = a.region.map(|(i, n)| {
        let level = scene.region_level().expect("set above");
        (level, i - 1, n, scene.share_leaf_range(level, i - 1, n))
    });
    let predicted = match &a.model {
        Some(m) => Some(predict::predict_into(
            &mut scene,
            m,
            a.head.as_deref(),
            a.ort_lib.as_deref(),
            &dragonpath::bake::predict::PredictParams {
                images_per_voxel: a.images_per_voxel,
                batch: a.batch,
                render_side: a.render_side,
            },
            share.as_ref().map(|s| s.3.clone()),
            a.json,
        )?),
        None => None,
    };
    let bake_ms = t.elapsed().as_secs_f64() * 1e3;
    match &share {
        Some((level, part, parts, _)) => dragonpath::scene::format::write_atomic(
            &a.out,
            &scene.part_bytes(*level, *part, *parts),
        )?,
        None => scene.save(&a.out)?,
    }
    if let (Some(p), false) = (&predicted, a.json) {
        println!(
            "predicted {} location images in {:.2} s ({:.0} images/s; model {:.2} s)",
            p.images,
            p.seconds,
            p.images as f64 / p.seconds.max(1e-9),
            p.model_seconds
        );
    }
    let size = std::fs::metadata(&a.out)
        .map(|m| m.len() as usize)
        .unwrap_or(0);
    if !a.json {
        println!("baked {} in {bake_ms:.0} ms", a.out.display());
    }
    print_info(
        &scene.info(),
        size,
        None,
        predicted.as_ref(),
        osm.map(|v| ("osm", v)),
        a.json,
    );
    Ok(())
}

/// A region index as JSON: level, edge, part, counts, block size percentiles, and with `all`
/// every entry with its cube in metres.
fn regions_json(
    (index, origin, cell): &(dragonpath::scene::region::RegionIndex, Vec3, f32),
    all: bool,
) -> serde_json::Value {
    let mut bytes: Vec<u64> = index.entries.iter().map(|e| e.length).collect();
    bytes.sort_unstable();
    let pct = |q: f64| {
        bytes
            .get(((bytes.len() as f64 - 1.0) * q).round() as usize)
            .copied()
            .unwrap_or(0)
    };
    let mut v = serde_json::json!({
        "level": index.level,
        "size_m": (1u64 << index.level) as f32 * cell,
        "part": index.part + 1,
        "parts": index.parts,
        "count": index.entries.len(),
        "leaves": index.entries.iter().map(|e| u64::from(e.leaves)).sum::<u64>(),
        "block_bytes_p50": pct(0.5),
        "block_bytes_max": pct(1.0),
    });
    if all {
        v["entries"] = index
            .entries
            .iter()
            .map(|e| {
                let (lo, hi) = e.bounds(*origin, *cell);
                serde_json::json!({
                    "min": lo.to_array(), "max": hi.to_array(),
                    "first_leaf": e.first_leaf, "leaves": e.leaves,
                    "triangles": e.triangles, "bytes": e.length,
                    "crc": format!("{:08x}", e.crc),
                })
            })
            .collect();
    }
    v
}

fn print_regions(v: &serde_json::Value) {
    println!(
        "regions       {} of {} m (level {}), part {} of {}; block bytes p50 {}, max {}",
        v["count"],
        v["size_m"],
        v["level"],
        v["part"],
        v["parts"],
        v["block_bytes_p50"],
        v["block_bytes_max"]
    );
    if let Some(es) = v["entries"].as_array() {
        println!(
            "  #      min (m)                      max (m)                     leaves  triangles    bytes  crc"
        );
        for (k, e) in es.iter().enumerate() {
            let p = |a: &serde_json::Value| {
                let f = |i: usize| a[i].as_f64().unwrap_or(0.0);
                format!("({:8.1}, {:7.1}, {:8.1})", f(0), f(1), f(2))
            };
            println!(
                "  {k:<6} {} {} {:>7} {:>10} {:>8}  {}",
                p(&e["min"]),
                p(&e["max"]),
                e["leaves"],
                e["triangles"],
                e["bytes"],
                e["crc"].as_str().unwrap_or("")
            );
        }
    }
}

fn print_part(
    index: &dragonpath::scene::region::RegionIndex,
    file_bytes: usize,
    mut v: serde_json::Value,
    json: bool,
) {
    if json {
        v["file_bytes"] = serde_json::json!(file_bytes);
        println!("{}", serde_json::json!({ "regions": v }));
        return;
    }
    println!(
        "part {} of {} of a scene baked by region ({} bytes): join all parts with `dragonpath merge`",
        index.part + 1,
        index.parts,
        file_bytes
    );
    print_regions(&v);
}

fn print_info(
    info: &SceneInfo,
    file_bytes: usize,
    load_ms: Option<f64>,
    predicted: Option<&dragonpath::bake::predict::PredictStats>,
    extra: Option<(&str, serde_json::Value)>,
    json: bool,
) {
    if json {
        let mut v = serde_json::to_value(info).expect("serializable");
        v["file_bytes"] = serde_json::json!(file_bytes);
        if let Some((k, x)) = extra {
            v[k] = x;
        }
        if let Some(p) = predicted {
            v["predicted"] = serde_json::to_value(p).expect("serializable");
        }
        if let Some(ms) = load_ms {
            v["load_ms"] = serde_json::json!(ms);
        }
        println!("{}", serde_json::to_string_pretty(&v).expect("json"));
        return;
    }
    let p = |a: [f32; 3]| format!("({:.1}, {:.1}, {:.1})", a[0], a[1], a[2]);
    println!(
        "leaves        {} (solid {}, free {}, surface {}, flyable {})",
        info.leaves, info.solid, info.free, info.surface, info.flyable
    );
    println!(
        "voxels        min {} m, largest leaf {} m, clearance {} m",
        info.min_voxel, info.max_leaf, info.clearance
    );
    println!(
        "bounds        {} .. {} m",
        p(info.bounds_min),
        p(info.bounds_max)
    );
    println!("triangles     {}", info.triangles);
    println!("adjacency     {} directed face links", info.adjacency);
    println!(
        "memory        {} bytes ({:.1} bytes/leaf for leaves+adjacency+compatibility), file {} bytes",
        info.bytes_in_memory, info.bytes_per_leaf, file_bytes
    );
    if let Some(ms) = load_ms {
        println!("load          {ms:.1} ms");
    }
    let labels: Vec<String> = info
        .labels
        .iter()
        .map(|(n, c)| format!("{n} {c}"))
        .collect();
    println!("labels        {}", labels.join(", "));
    println!(
        "actions       {} (compatibility: {})",
        info.actions.join(", "),
        info.compat_source
    );
    // 7 decimals of a degree are about a centimetre.
    match &info.geo {
        Some(g) => println!(
            "geo frame     origin lat {:.7}°, lon {:.7}°, {:.3} m above the WGS84 ellipsoid; x east, y up, z south",
            g.lat_deg, g.lon_deg, g.height_m
        ),
        None => println!("geo frame     none"),
    }
}

fn cmd_plan(a: PlanArgs) -> Res<()> {
    let scene = Scene::load(&a.scene).map_err(|e| named(&a.scene, e))?;
    let mut params = PlanParams {
        seed: a.seed,
        ..Default::default()
    };
    params.mode = match a.mode.as_str() {
        "flying" => Mode::Flying,
        "surface" => Mode::Surface,
        m => return Err(format!("unknown --mode {m:?} (flying, surface)").into()),
    };
    if !(0.0..=1.0).contains(&a.min_compatibility) {
        return Err(format!(
            "--min-compatibility {}: must be in [0, 1]",
            a.min_compatibility
        )
        .into());
    }
    params.min_compatibility = a.min_compatibility;
    if let Some(d) = a.deadline_ms.filter(|d| !(d.is_finite() && *d > 0.0)) {
        return Err(
            format!("--deadline-ms {d}: a positive number of milliseconds is needed").into(),
        );
    }
    params.deadline_ms = a.deadline_ms;
    params.below_floor = match a.below_floor.as_str() {
        "best" => BelowFloor::BestAvailable,
        "drop" => BelowFloor::Drop,
        "fail" => BelowFloor::Fail,
        b => return Err(format!("unknown --below-floor {b:?} (best, drop, fail)").into()),
    };
    // The ablation goes last: `--ablate compatibility` turns the floor off whatever it was.
    apply_ablations(&mut params, &a.ablate, a.traditional)?;
    // Yaw may be any angle (it wraps); a pitch beyond straight up or down is a typo.
    if !a.yaw.is_finite() {
        return Err(format!("--yaw {}: an angle in degrees is needed", a.yaw).into());
    }
    if !(-90.0..=90.0).contains(&a.pitch) {
        return Err(format!("--pitch {}: degrees in [-90, 90] are needed", a.pitch).into());
    }
    // `--story "sleep, sit"` as the shell passes it: the spaces are not part of the names.
    let mut story: Vec<StoryStep> = a.story.iter().map(|s| StoryStep::new(s.trim())).collect();
    for (action, pos) in &a.fix {
        let step = story
            .iter_mut()
            .find(|s| s.action.eq_ignore_ascii_case(action) && s.fixed.is_none())
            .ok_or_else(|| format!("--fix {action}: no such (unfixed) action in the story"))?;
        step.fixed = Some(*pos);
    }
    let mut req = PlanRequest::new(UserPose::looking(a.user, a.yaw, a.pitch), story);
    req.params = params;
    req.creature = a.creature.map(|c| dragonpath::plan::Creature {
        position: c,
        heading: Vec3::ZERO,
    });
    // The per-scene setup an engine pays once (the occlusion mesh of the curve's exact checks,
    // the candidate lists), apart: the plan's own timings are then a plan's, as in `bench`.
    let t = Instant::now();
    scene.exact_mesh();
    let prepared = dragonpath::plan::Prepared::new(&scene);
    let scene_setup_ms = t.elapsed().as_secs_f64() * 1e3;
    let plan = dragonpath::plan::plan_with(&scene, &prepared, &req, None)?;
    if a.json {
        println!(
            "{}",
            serde_json::to_string_pretty(&plan_json(&plan)).expect("json")
        );
    } else {
        print_plan(&plan);
        println!(
            "(before it, once per scene: occlusion mesh and candidate lists {scene_setup_ms:.1} ms)"
        );
    }
    Ok(())
}

/// The JSON form of a plan: the one schema of `plan --json` and of every plan in the demo's
/// `summary.json` (which adds a name, the user and per-waypoint ranks).
pub fn plan_json(p: &Plan) -> serde_json::Value {
    serde_json::json!({
        "waypoints": p.waypoints,
        "dropped": p.dropped,
        "costs": p.costs,
        "metrics": p.metrics,
        "timings": p.timings,
        "deadline_hit": p.deadline_hit,
        "iterations": p.iterations,
        "pruned": p.pruned,
        "expansions": p.expansions,
        "curve": p.curve.pieces().iter().map(|q| q.map(|v| v.to_array())).collect::<Vec<_>>(),
    })
}

fn print_plan(p: &Plan) {
    for w in &p.waypoints {
        let mut notes = String::new();
        if w.fixed {
            notes += "  (fixed)";
        }
        if w.below_floor {
            notes += "  below its compatibility floor (no place within D_max reached it)";
        }
        // What an app cues the user with: no viewer sees the place.
        if w.visibility <= 0.0 {
            notes += &format!(
                "  out of view: look yaw {:.0}°, pitch {:.0}°",
                w.look_yaw_deg, w.look_pitch_deg
            );
        }
        println!(
            "{:<8} at ({:7.1}, {:5.1}, {:7.1})  compatibility {:.2}  visibility {:.2}{notes}",
            w.action, w.position.x, w.position.y, w.position.z, w.compatibility, w.visibility,
        );
    }
    for d in &p.dropped {
        println!(
            "{:<8} dropped (step {}): the best place within D_max has compatibility {:.3}, below its floor {:.3}",
            d.action, d.step, d.best, d.floor
        );
    }
    let m = &p.metrics;
    println!(
        "curve: {:.0} m, {:.0} % visible, max turn {:.0}°, distance to user mean {:.0} m / min {:.0} m",
        m.length,
        m.visible_fraction * 100.0,
        m.max_turn_deg,
        m.mean_distance,
        m.min_distance
    );
    let c = &p.costs;
    println!(
        "cost {:.1} = compatibility {:.1} + waypoint visibility {:.1} + path visibility {:.1} + distance {:.1} + smoothness {:.1}",
        c.total,
        c.compatibility,
        c.waypoint_visibility,
        c.path_visibility,
        c.distance,
        c.smoothness
    );
    println!(
        "{} iterations ({} pruned), {} expansions, {:.1} ms{}",
        p.iterations,
        p.pruned,
        p.expansions,
        p.timings.total_ms,
        if p.deadline_hit {
            " (deadline hit: best so far)"
        } else {
            ""
        }
    );
}

fn main() {
    // Behave like other Unix tools when the reader of our output goes away (`| head`).
    #[cfg(unix)]
    // SAFETY: restoring the default disposition of SIGPIPE before any thread starts.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
    // A full disk (or /dev/full) under our stdout is an error to report, not a panic: the
    // output is printed with print! in many places, and this is where their failure ends.
    let default_hook = std::panic::take_hook();
    std::panic::set_hook(Box::new(move |info| {
        let p = info.payload();
        let msg = p
            .downcast_ref::<String>()
            .map(String::as_str)
            .or_else(|| p.downcast_ref::<&str>().copied())
            .unwrap_or("");
        if let Some(why) = msg.strip_prefix("failed printing to stdout: ") {
            eprintln!("dragonpath: error: cannot write the output: {why}");
            std::process::exit(1);
        }
        default_hook(info);
    }));
    std::process::exit(exit_code());
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The bake's arguments as the shell would give them.
    fn bake_args(args: &[&str]) -> BakeArgs {
        let argv = ["dragonpath", "bake"].iter().chain(args).copied();
        match Cli::try_parse_from(argv)
            .unwrap_or_else(|e| panic!("{args:?}: {e}"))
            .cmd
        {
            Cmd::Bake(a) => *a,
            _ => unreachable!("a bake"),
        }
    }

    #[test]
    fn options_of_another_source_are_refused_not_ignored() {
        let out = ["--out", "x.dpscene"];
        for (extra, name) in [
            (&["--bbox", "1,2,3,4"][..], "--bbox"),
            (&["--around", "60,25,500"], "--around"),
            (&["--origin", "60,25"], "--origin"),
            (&["--dem", "nonexist.asc"], "--dem"),
            (&["--labels", "nonexist.labels"], "--labels"),
            (&["--label", "tree"], "--label"),
        ] {
            let args: Vec<&str> = ["--preset", "small"]
                .iter()
                .chain(extra)
                .chain(&out)
                .copied()
                .collect();
            let e = check_bake_sources(&bake_args(&args)).unwrap_err();
            assert!(e.starts_with(name), "{args:?}: {e}");
        }
        let both = [
            "--mesh", "m.obj", "--label", "tree", "--labels", "l.labels", "--out", "x",
        ];
        assert!(check_bake_sources(&bake_args(&both)).is_err());
        let fine = ["--mesh", "m.obj", "--labels", "l.labels", "--out", "x"];
        assert!(check_bake_sources(&bake_args(&fine)).is_ok());
    }

    #[test]
    fn coordinates_south_and_west_parse_without_an_equals_sign() {
        let a = bake_args(&[
            "--osm",
            "x.osm.pbf",
            "--origin",
            "-33.9,151.2",
            "--around",
            "-33.9,-151.2,500",
            "--pond",
            "-10,0,-10,3",
            "--out",
            "x",
        ]);
        assert_eq!(a.origin.map(|o| [o[0], o[1]]), Some([-33.9, 151.2]));
        assert_eq!(a.around, Some([-33.9, -151.2, 500.0]));
        assert_eq!(a.pond, vec![[-10.0, 0.0, -10.0, 3.0]]);
        let b = bake_args(&[
            "--osm",
            "x.osm.pbf",
            "--bbox",
            "-34,151,-33,152",
            "--out",
            "x",
        ]);
        assert_eq!(b.bbox, Some([-34.0, 151.0, -33.0, 152.0]));
    }
}
