//! `bake --model`, `train-head` and `predict`: the learned location-compatibility predictor.

use super::Res;
use dragonpath::bake::head::{Head, TrainParams, TrainReport};
use dragonpath::bake::predict::{
    Model, PredictParams, PredictStats, Predictor, predict_scene_in, preprocess_batch,
};
use dragonpath::scene::Scene;
use dragonpath::scene::labels::DEFAULT_ACTIONS;
use indicatif::{ProgressBar, ProgressStyle};
use std::io::IsTerminal;
use std::path::{Path, PathBuf};

/// Largest image file `train-head` and `predict` read, bytes.
const MAX_IMAGE_FILE: u64 = 64 << 20;
/// Images per backbone run in `train-head` and `predict`.
const BATCH: usize = 32;

fn bar(quiet: bool, what: &str) -> Option<ProgressBar> {
    (!quiet && std::io::stderr().is_terminal()).then(|| {
        let b = ProgressBar::new(1000);
        b.set_style(
            ProgressStyle::with_template(&format!("{what} {{bar:40}} {{percent:>3}}% {{elapsed}}"))
                .expect("static template"),
        );
        b
    })
}

/// Replaces `scene`'s compatibility with the model's (the bake path of `--model`).
pub fn predict_into(
    scene: &mut Scene,
    model: &Path,
    head: Option<&Path>,
    ort_lib: Option<&Path>,
    params: &PredictParams,
    leaves: Option<std::ops::Range<u32>>,
    quiet: bool,
) -> Res<PredictStats> {
    let mut p = Predictor::load(model, head, ort_lib, scene.actions())?;
    let b = bar(quiet, "predicting");
    let mut cb = |f: f32| {
        if let Some(b) = &b {
            b.set_position((f * 1000.0) as u64);
        }
        true
    };
    let all = 0..scene.octree().leaf_count() as u32;
    let stats = predict_scene_in(scene, &mut p, params, leaves.unwrap_or(all), Some(&mut cb))?;
    if let Some(b) = b {
        b.finish_and_clear();
    }
    Ok(stats)
}

/// Reads an image file (PNG or JPEG) as RGB8.
fn read_rgb8(path: &Path) -> Res<image::RgbImage> {
    let len = std::fs::metadata(path)
        .map_err(|e| format!("{}: {e}", path.display()))?
        .len();
    if len > MAX_IMAGE_FILE {
        return Err(format!(
            "{}: {len} bytes, larger than {MAX_IMAGE_FILE}",
            path.display()
        )
        .into());
    }
    let img = image::ImageReader::open(path)
        .and_then(|r| r.with_guessed_format())
        .map_err(|e| format!("{}: {e}", path.display()))?
        .decode()
        .map_err(|e| format!("{}: not a readable PNG or JPEG image: {e}", path.display()))?;
    Ok(img.to_rgb8())
}

/// Reads image files (any sizes) into one model input batch of `(w, h)` images.
fn read_batch(files: &[PathBuf], (w, h): (usize, usize)) -> Res<Vec<f32>> {
    let mut input = Vec::with_capacity(files.len() * 3 * h * w);
    for f in files {
        let img = read_rgb8(f)?;
        let (iw, ih) = (img.width() as usize, img.height() as usize);
        input.extend(preprocess_batch(img.as_raw(), 1, (iw, ih), (w, h))?);
    }
    Ok(input)
}

/// Runs `model` on image files in batches, each resized to the model's input; returns the
/// outputs `[n, d]` and `d`.
fn run_files(model: &mut Model, files: &[PathBuf], quiet: bool) -> Res<(Vec<f32>, usize)> {
    let (h, w) = model.input_hw;
    let b = bar(quiet, "images");
    let (mut out, mut d) = (Vec::new(), 0);
    for (k, chunk) in files.chunks(BATCH).enumerate() {
        let (y, dd) = model.run(read_batch(chunk, (w, h))?, chunk.len(), h, w)?;
        out.extend(y);
        d = dd;
        if let Some(b) = &b {
            b.set_position(((k + 1) * BATCH * 1000 / files.len().max(1)).min(1000) as u64);
        }
    }
    if let Some(b) = b {
        b.finish_and_clear();
    }
    Ok((out, d))
}

fn is_image(p: &Path) -> bool {
    matches!(
        p.extension()
            .and_then(|e| e.to_str())
            .map(str::to_ascii_lowercase)
            .as_deref(),
        Some("png" | "jpg" | "jpeg")
    )
}

/// Labelled images under `dir`: one folder per label set, named by its actions joined with
/// `+` (`swim/`, `drink+sit/`). Returns the files, the action names (the paper's five first,
/// in their order, then others sorted) and the 0/1 targets `[n, |A|]`.
pub fn labelled_images(dir: &Path) -> Res<(Vec<PathBuf>, Vec<String>, Vec<f32>)> {
    let read = |d: &Path| -> Res<Vec<PathBuf>> {
        let mut v: Vec<PathBuf> = std::fs::read_dir(d)
            .map_err(|e| format!("{}: {e}", d.display()))?
            .filter_map(|e| e.ok().map(|e| e.path()))
            .collect();
        v.sort();
        Ok(v)
    };
    let mut groups = Vec::new();
    for sub in read(dir)?.into_iter().filter(|p| p.is_dir()) {
        let name = sub
            .file_name()
            .unwrap_or_default()
            .to_string_lossy()
            .to_lowercase();
        let labels: Vec<String> = name.split('+').map(|s| s.trim().to_string()).collect();
        if labels.iter().any(|l| l.is_empty()) {
            return Err(
                format!("{}: an empty action name in the folder name", sub.display()).into(),
            );
        }
        let files: Vec<PathBuf> = read(&sub)?.into_iter().filter(|p| is_image(p)).collect();
        groups.push((labels, files));
    }
    let mut actions: Vec<String> = DEFAULT_ACTIONS
        .iter()
        .map(|s| s.to_string())
        .filter(|a| groups.iter().any(|(l, _)| l.contains(a)))
        .collect();
    let mut others: Vec<String> = groups
        .iter()
        .flat_map(|(l, _)| l.iter().cloned())
        .filter(|a| !actions.contains(a))
        .collect();
    others.sort();
    others.dedup();
    actions.extend(others);
    let (mut files, mut targets) = (Vec::new(), Vec::new());
    for (labels, fs) in groups {
        for f in fs {
            files.push(f);
            targets.extend(
                actions
                    .iter()
                    .map(|a| if labels.contains(a) { 1.0 } else { 0.0 }),
            );
        }
    }
    if files.is_empty() {
        return Err(format!(
            "{}: no PNG or JPEG images in sub-folders named by action (e.g. swim/, drink+sit/)",
            dir.display()
        )
        .into());
    }
    Ok((files, actions, targets))
}

/// `dragonpath train-head`: prototypes (eq. 1) then BCE fine-tuning (eq. 2) on backbone features.
pub fn train_head(
    backbone: &Path,
    images: &Path,
    out: &Path,
    ort_lib: Option<&Path>,
    train: &TrainParams,
    json: bool,
) -> Res<()> {
    let (files, actions, targets) = labelled_images(images)?;
    let mut m = Model::load(backbone, ort_lib)?;
    let (features, d) = run_files(&mut m, &files, json)?;
    let mut head =
        Head::from_prototypes(m.source.clone(), actions.clone(), &features, d, &targets)?;
    let TrainReport {
        bce_initial,
        bce_final,
    } = head.fine_tune(&features, &targets, train)?;
    let p = head.predict(&features)?;
    let a = actions.len();
    let accuracy: Vec<f64> = (0..a)
        .map(|k| {
            let right = (0..files.len())
                .filter(|&i| (p[i * a + k] > 0.5) == (targets[i * a + k] > 0.5))
                .count();
            right as f64 / files.len() as f64
        })
        .collect();
    head.save(out)?;
    if json {
        let r = serde_json::json!({
            "images": files.len(), "feature_length": d, "actions": actions,
            "bce_initial": bce_initial, "bce_final": bce_final,
            "training_accuracy": accuracy, "out": out.display().to_string(),
        });
        println!("{}", serde_json::to_string_pretty(&r).expect("json"));
    } else {
        println!(
            "{} images, {} actions, {d} features; BCE {bce_initial:.4} (prototypes) → {bce_final:.4} (fine-tuned)",
            files.len(),
            a
        );
        for (name, acc) in actions.iter().zip(&accuracy) {
            println!("  {name:<10} training accuracy {:.1} %", acc * 100.0);
        }
        println!("wrote {}", out.display());
    }
    Ok(())
}

/// `dragonpath predict`: compatibility of each action for each image file.
pub fn predict_files(
    model: &Path,
    head: Option<&Path>,
    ort_lib: Option<&Path>,
    files: &[PathBuf],
    json: bool,
) -> Res<()> {
    let defaults: Vec<String> = DEFAULT_ACTIONS.iter().map(|s| s.to_string()).collect();
    let mut p = Predictor::load(model, head, ort_lib, &defaults)?;
    let (w, h) = p.input_size();
    let mut rows = Vec::new();
    for chunk in files.chunks(BATCH) {
        rows.extend(p.predict_preprocessed(read_batch(chunk, (w, h))?, chunk.len())?);
    }
    let a = p.actions().len();
    if json {
        let v: Vec<_> = files
            .iter()
            .zip(rows.chunks(a))
            .map(|(f, z)| {
                let m: serde_json::Map<_, _> = p
                    .actions()
                    .iter()
                    .zip(z)
                    .map(|(n, v)| (n.clone(), serde_json::json!(v)))
                    .collect();
                serde_json::json!({"image": f.display().to_string(), "compatibility": m})
            })
            .collect();
        let r = serde_json::json!({"model": p.source, "images": v});
        println!("{}", serde_json::to_string_pretty(&r).expect("json"));
    } else {
        println!("model {}", p.source);
        print!("{:<40}", "image");
        for n in p.actions() {
            print!(" {n:>7}");
        }
        println!();
        for (f, z) in files.iter().zip(rows.chunks(a)) {
            print!("{:<40}", f.display());
            for v in z {
                print!(" {v:>7.3}");
            }
            println!();
        }
    }
    Ok(())
}

/// `dragonpath bench --model FILE`: images/s of a bare ONNX Runtime session against the bake
/// path on the same model and batch, measured in alternating rounds; medians.
///
/// - `bare`: `Session::run` on one ready input tensor per batch (nothing else);
/// - `engine_images`: [`Predictor::predict_rgb8`] on RGB8 images at the model's input size —
///   what `dp_scene_predict` does per batch (preprocessing, tensor, run, range check);
/// - `bake`: [`predict_samples`] on campus locations — render, preprocess, run, overlapped.
pub fn bench_predictor(
    model: &Path,
    head: Option<&Path>,
    ort_lib: Option<&Path>,
    batch: usize,
    rounds: usize,
) -> Res<serde_json::Value> {
    use dragonpath::bake::predict::{predict_samples, runtime_library, session_from_memory};
    use dragonpath::bake::procedural::{Preset, generate};
    use dragonpath::bake::sampling::sample_locations;
    use dragonpath::bake::{BakeParams, bake};
    use std::time::Instant;
    let scene = bake(&generate(Preset::Campus, 1), &BakeParams::default(), None)?;
    let mut p = Predictor::load(model, head, ort_lib, scene.actions())?;
    let (w, h) = p.input_size();
    let batch = batch.max(1);
    let samples: Vec<_> = sample_locations(&scene, 1)?
        .into_iter()
        .step_by(97)
        .take(batch)
        .collect();
    if samples.len() < batch {
        return Err(format!("the campus has fewer than {batch} sampled locations").into());
    }
    let mut pixels = vec![0u8; batch * w * h * 3];
    for (img, s) in pixels.chunks_mut(w * h * 3).zip(&samples) {
        dragonpath::bake::render::render_location(&scene, s, w as u32, h as u32, img)?;
    }
    let input = preprocess_batch(&pixels, batch, (w, h), (w, h))?;
    let bytes = std::fs::read(model).map_err(|e| format!("{}: {e}", model.display()))?;
    let mut bare = session_from_memory(
        &runtime_library(ort_lib)?,
        &bytes,
        &model.display().to_string(),
    )?;
    let name = bare.inputs()[0].name().to_string();
    let tensor = ort::value::Tensor::from_array(([batch, 3, h, w], input))?;
    let params = PredictParams {
        batch,
        ..Default::default()
    };
    // One warm-up of each, then alternate.
    bare.run(ort::inputs![name.as_str() => &tensor])?;
    p.predict_rgb8(&pixels, batch, w, h)?;
    let (mut t_bare, mut t_engine, mut t_bake) = (Vec::new(), Vec::new(), Vec::new());
    for _ in 0..rounds.max(1) {
        let t = Instant::now();
        bare.run(ort::inputs![name.as_str() => &tensor])?;
        t_bare.push(t.elapsed().as_secs_f64());
        let t = Instant::now();
        p.predict_rgb8(&pixels, batch, w, h)?;
        t_engine.push(t.elapsed().as_secs_f64());
        // Three batches, so rendering the next overlaps the model as in a bake.
        let three: Vec<_> = samples.iter().cycle().take(3 * batch).copied().collect();
        let t = Instant::now();
        predict_samples(&scene, &mut p, &three, &params, None)?;
        t_bake.push(t.elapsed().as_secs_f64() / 3.0);
    }
    let per_s = |v: &[f64]| batch as f64 / super::bench::percentile(v, 0.5);
    let (bare_ips, engine_ips, bake_ips) = (per_s(&t_bare), per_s(&t_engine), per_s(&t_bake));
    Ok(serde_json::json!({
        "model": p.source, "input": [w, h], "batch": batch, "rounds": rounds,
        "bare_images_per_s": bare_ips,
        "engine_images_per_s": engine_ips,
        "bake_images_per_s": bake_ips,
        "engine_vs_bare": engine_ips / bare_ips,
        "bake_vs_bare": bake_ips / bare_ips,
    }))
}
