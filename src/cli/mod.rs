//! Command-line front end: `bake`, `info`, `demo`.

use clap::{Args, Parser, Subcommand};
use dragonpath::bake::import::{self, LabelRules};
use dragonpath::bake::procedural::{self, Preset};
use dragonpath::bake::{BakeParams, TriangleSoup, bake, virtual_objects};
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
    Bake(BakeArgs),
    /// Describe a .dpscene file.
    Info {
        /// The scene file.
        file: PathBuf,
        /// Machine-readable output.
        #[arg(long)]
        json: bool,
    },
    /// Bake and describe the built-in campus (the paper's scenarios follow in later releases).
    Demo {
        /// Output folder.
        #[arg(long, default_value = "dragonpath-demo")]
        out: PathBuf,
        /// Seed of the procedural campus.
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Machine-readable output.
        #[arg(long)]
        json: bool,
    },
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
    /// Finest voxel edge, metres.
    #[arg(long, default_value_t = 2.0)]
    min_voxel: f32,
    /// Largest free leaf edge, metres.
    #[arg(long, default_value_t = 32.0)]
    max_leaf: f32,
    /// Creature clearance radius, metres.
    #[arg(long, default_value_t = 1.0)]
    clearance: f32,
    /// Add a virtual pond: X,Y,Z,RADIUS (metres; Y is the ground height). Repeatable.
    #[arg(long, value_parser = parse_pond)]
    pond: Vec<[f32; 4]>,
    /// Output .dpscene file.
    #[arg(long)]
    out: PathBuf,
    /// Machine-readable output, no progress bar.
    #[arg(long)]
    json: bool,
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
pub fn main() -> i32 {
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

fn run(cli: Cli) -> Res<()> {
    match cli.cmd {
        Cmd::Bake(a) => cmd_bake(a),
        Cmd::Info { file, json } => {
            let bytes =
                std::fs::read(&file).map_err(|e| format!("reading {}: {e}", file.display()))?;
            let t = Instant::now();
            let scene =
                Scene::from_bytes(&bytes).map_err(|e| format!("{}: {e}", file.display()))?;
            let load_ms = t.elapsed().as_secs_f64() * 1e3;
            print_info(&scene.info(), bytes.len(), Some(load_ms), json);
            Ok(())
        }
        Cmd::Demo { out, seed, json } => {
            std::fs::create_dir_all(&out)
                .map_err(|e| format!("creating {}: {e}", out.display()))?;
            let path = out.join(format!("campus-{seed}.dpscene"));
            let scene = match Scene::load(&path) {
                Ok(s) => s,
                Err(_) => {
                    let soup = procedural::generate(Preset::Campus, seed);
                    let s = bake_with_bar(&soup, &BakeParams::default(), json)?;
                    s.save(&path)?;
                    s
                }
            };
            let size = std::fs::metadata(&path)
                .map(|m| m.len() as usize)
                .unwrap_or(0);
            if !json {
                println!("campus scene (seed {seed}) baked to {}", path.display());
            }
            print_info(&scene.info(), size, None, json);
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

fn cmd_bake(a: BakeArgs) -> Res<()> {
    let t = Instant::now();
    let mut soup = if let Some(p) = a.preset {
        procedural::generate(p, a.seed)
    } else if let Some(m) = &a.mesh {
        let mut rules = match &a.labels {
            Some(f) => LabelRules::load(f)?,
            None => LabelRules::default(),
        };
        rules.single = a.label.clone();
        import::import_mesh(m, &rules)?
    } else if let Some(o) = &a.osm {
        let (soup, stats) = import::osm::import_osm(o)?;
        if !a.json {
            eprintln!(
                "OSM: {} buildings, {} trees ({} woods), {} water areas, {} streams, {} lawns, {} roads (© OpenStreetMap contributors, ODbL)",
                stats.buildings.len(),
                stats.trees.len(),
                stats.woods,
                stats.water.len(),
                stats.streams,
                stats.grass.len(),
                stats.roads
            );
        }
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
    let scene = bake_with_bar(&soup, &params, a.json)?;
    let bake_ms = t.elapsed().as_secs_f64() * 1e3;
    scene.save(&a.out)?;
    let size = std::fs::metadata(&a.out)
        .map(|m| m.len() as usize)
        .unwrap_or(0);
    if !a.json {
        println!("baked {} in {bake_ms:.0} ms", a.out.display());
    }
    print_info(&scene.info(), size, None, a.json);
    Ok(())
}

fn print_info(info: &SceneInfo, file_bytes: usize, load_ms: Option<f64>, json: bool) {
    if json {
        let mut v = serde_json::to_value(info).expect("serializable");
        v["file_bytes"] = serde_json::json!(file_bytes);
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
}
