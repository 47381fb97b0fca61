//! The learned location-compatibility predictor on ONNX Runtime (cargo feature `onnx`).
//!
//! Model contract (a), a full predictor: input `image` float32 `[N, 3, H, W]` (ImageNet-normalised
//! RGB), output `[N, |A|]` in `[0, 1]`. Contract (b), a backbone: output `[N, d]` features. The
//! ONNX Runtime library is loaded at run time from an explicit path or `ORT_DYLIB_PATH`
//! (`load-dynamic`: nothing is downloaded at build time); a missing or incompatible library is
//! an error with the path in it.
//!
//! Over 700 lines with its tests: the tests run the real ONNX Runtime on the committed fixture
//! models against numpy references, and belong beside the pipeline they check.

use super::head::Head;
use super::render::render_location;
use super::sampling::{LocationSample, average_per_leaf, sample_locations};
use crate::bake::BakeError;
use crate::scene::{LeafId, Scene};
use ort::session::Session;
use ort::value::Tensor;
use rayon::prelude::*;
use std::path::{Path, PathBuf};

fn ort_err(what: &str, e: impl std::fmt::Display) -> BakeError {
    BakeError::Invalid(format!("ONNX Runtime: {what}: {e}"))
}

/// Where the ONNX Runtime shared library is: `explicit`, else `ORT_DYLIB_PATH`.
pub fn runtime_library(explicit: Option<&Path>) -> Result<PathBuf, BakeError> {
    let p = match explicit {
        Some(p) => p.to_path_buf(),
        None => std::env::var_os("ORT_DYLIB_PATH").map(PathBuf::from).ok_or_else(|| {
            BakeError::Unavailable("ONNX Runtime not found: pass --ort-lib PATH or set ORT_DYLIB_PATH to libonnxruntime".into())
        })?,
    };
    if !p.is_file() {
        return Err(BakeError::Unavailable(format!(
            "ONNX Runtime library {} does not exist",
            p.display()
        )));
    }
    Ok(p)
}

/// ImageNet channel means the models expect (RGB, after scaling to `[0, 1]`).
pub const IMAGENET_MEAN: [f32; 3] = [0.485, 0.456, 0.406];
/// ImageNet channel standard deviations.
pub const IMAGENET_STD: [f32; 3] = [0.229, 0.224, 0.225];
/// Input side used when a model leaves its height or width dynamic, pixels (ResNet's).
pub const DEFAULT_INPUT_SIDE: usize = 224;
/// Largest side the built-in renderer uses by default, pixels ([`PredictParams::render_side`]).
pub const DEFAULT_RENDER_SIDE: u32 = 64;
/// Largest [`PredictParams::render_side`], pixels: flat-shaded label colours gain nothing
/// past it, and a batch's pixels are allocated from it.
pub const MAX_RENDER_SIDE: u32 = 256;
/// ONNX metadata key naming a full predictor's output columns, comma-separated.
pub const ACTIONS_METADATA_KEY: &str = "dragonpath.actions";

/// A loaded ONNX model of either contract.
pub struct Model {
    session: Session,
    input: String,
    /// Input height and width, pixels.
    pub input_hw: (usize, usize),
    /// Output names from the model's [`ACTIONS_METADATA_KEY`] metadata, if it has it.
    pub declared_actions: Option<Vec<String>>,
    /// Provenance recorded in baked scenes: `model:<file>#<crc32 of the bytes>`.
    pub source: String,
}

impl Model {
    /// Loads `model` with the ONNX Runtime library at `ort_lib` (or `ORT_DYLIB_PATH`).
    pub fn load(model: &Path, ort_lib: Option<&Path>) -> Result<Model, BakeError> {
        let lib = runtime_library(ort_lib)?;
        let bytes = std::fs::read(model).map_err(|e| BakeError::Io {
            op: "reading",
            path: model.to_path_buf(),
            source: e,
        })?;
        let session = session_from_memory(&lib, &bytes, &model.display().to_string())?;
        let input_meta = session
            .inputs()
            .first()
            .ok_or_else(|| ort_err("model", "no inputs"))?;
        let input = input_meta.name().to_string();
        let shape: Vec<i64> = input_meta
            .dtype()
            .tensor_shape()
            .map(|s| s.to_vec())
            .unwrap_or_default();
        let side = |d: Option<&i64>| match d {
            Some(&v) if v > 0 => v as usize,
            _ => DEFAULT_INPUT_SIDE,
        };
        if shape.len() != 4 || (shape[1] > 0 && shape[1] != 3) {
            return Err(BakeError::Invalid(format!(
                "{}: input {input:?} has shape {shape:?}; the contract is float32 [N, 3, H, W]",
                model.display()
            )));
        }
        let input_hw = (side(shape.get(2)), side(shape.get(3)));
        let declared_actions = session
            .metadata()
            .ok()
            .and_then(|m| m.custom(ACTIONS_METADATA_KEY))
            .map(|s| s.split(',').map(|a| a.trim().to_string()).collect());
        let name = model
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        Ok(Model {
            session,
            input,
            input_hw,
            declared_actions,
            source: format!("model:{name}#{:08x}", crc32fast::hash(&bytes)),
        })
    }

    /// Runs a batch of `n` images laid out `[n, 3, h, w]` (taken by value: it becomes the
    /// input tensor without a copy); returns `[n, outputs]` row-major and the outputs per image.
    pub fn run(
        &mut self,
        images: Vec<f32>,
        n: usize,
        h: usize,
        w: usize,
    ) -> Result<(Vec<f32>, usize), BakeError> {
        if images.len() != n * 3 * h * w || n == 0 {
            return Err(BakeError::Invalid(format!(
                "{} floats for {n} images of 3×{h}×{w}",
                images.len()
            )));
        }
        let t =
            Tensor::from_array(([n, 3, h, w], images)).map_err(|e| ort_err("input tensor", e))?;
        let out = self
            .session
            .run(ort::inputs![self.input.as_str() => t])
            .map_err(|e| ort_err("run", e))?;
        let (shape, data) = out[0]
            .try_extract_tensor::<f32>()
            .map_err(|e| ort_err("output", e))?;
        let d = if shape.len() == 2 && shape[0] as usize == n {
            shape[1] as usize
        } else {
            return Err(ort_err(
                "output",
                format!("shape {shape:?}, expected [{n}, d]"),
            ));
        };
        Ok((data.to_vec(), d))
    }
}

/// A session on the model `bytes` (called `name` in errors) in the process's one ONNX Runtime
/// environment (ONNX Runtime allows one per process: made from `lib` on first use, shared after).
pub fn session_from_memory(lib: &Path, bytes: &[u8], name: &str) -> Result<Session, BakeError> {
    static ENV: parking_lot::Mutex<Option<(PathBuf, ort::environment::Environment)>> =
        parking_lot::Mutex::new(None);
    let mut g = ENV.lock();
    if g.is_none() {
        fn unavailable(what: String, e: impl std::fmt::Display) -> BakeError {
            BakeError::Unavailable(format!("ONNX Runtime: {what}: {e}"))
        }
        let env = ort::init_from(lib)
            .map_err(|e| unavailable(format!("loading {}", lib.display()), e))?
            .build()
            .map_err(|e| unavailable("creating the environment".into(), e))?;
        *g = Some((lib.to_path_buf(), env));
    }
    let (loaded, env) = g.as_ref().expect("set above");
    if *loaded != lib {
        return Err(BakeError::Unavailable(format!(
            "ONNX Runtime is already loaded from {} in this process; cannot switch to {}",
            loaded.display(),
            lib.display()
        )));
    }
    Session::builder(env)
        .map_err(|e| ort_err("session builder", e))?
        .commit_from_memory(bytes)
        .map_err(|e| ort_err(&format!("loading model {name}"), e))
}

/// Resizes an RGB8 image (`w × h × 3`, rows top to bottom) to `out_w × out_h` (bilinear),
/// scales to `[0, 1]`, normalises with [`IMAGENET_MEAN`] / [`IMAGENET_STD`] and writes it
/// planar (`[3, out_h, out_w]`) into `dst`.
pub fn preprocess_rgb8(
    pixels: &[u8],
    w: usize,
    h: usize,
    out_w: usize,
    out_h: usize,
    dst: &mut [f32],
) -> Result<(), BakeError> {
    if w == 0 || h == 0 || pixels.len() != w * h * 3 {
        return Err(BakeError::Invalid(format!(
            "{} bytes for a {w}×{h} RGB8 image",
            pixels.len()
        )));
    }
    if dst.len() != 3 * out_w * out_h {
        return Err(BakeError::Invalid(
            "preprocess: output size mismatch".into(),
        ));
    }
    let resized;
    let src: &[u8] = if (w, h) == (out_w, out_h) {
        pixels
    } else {
        let img = image::RgbImage::from_raw(w as u32, h as u32, pixels.to_vec())
            .expect("length checked above");
        resized = image::imageops::resize(
            &img,
            out_w as u32,
            out_h as u32,
            image::imageops::FilterType::Triangle,
        );
        resized.as_raw()
    };
    let plane = out_w * out_h;
    for (i, px) in src.chunks_exact(3).enumerate() {
        for c in 0..3 {
            dst[c * plane + i] = (f32::from(px[c]) / 255.0 - IMAGENET_MEAN[c]) / IMAGENET_STD[c];
        }
    }
    Ok(())
}

/// A location-compatibility predictor: a full model (contract a), or a backbone with a
/// prototype [`Head`] (contract b).
pub struct Predictor {
    model: Model,
    head: Option<Head>,
    actions: Vec<String>,
    /// Provenance recorded in baked scenes: the model's, plus the head's file and hash.
    pub source: String,
}

impl Predictor {
    /// Loads a full predictor (`head` = `None`) or a backbone and its head file.
    ///
    /// A full predictor's output columns are named by its [`ACTIONS_METADATA_KEY`] metadata;
    /// without it they are taken to be `default_actions` (the scene's), if the counts agree.
    pub fn load(
        model: &Path,
        head: Option<&Path>,
        ort_lib: Option<&Path>,
        default_actions: &[String],
    ) -> Result<Predictor, BakeError> {
        let m = Model::load(model, ort_lib)?;
        match head {
            Some(hp) => {
                let (h, crc) = Head::load_hashed(hp)?;
                if h.backbone != m.source {
                    return Err(BakeError::Invalid(format!(
                        "{} was trained on backbone {}, not {}",
                        hp.display(),
                        h.backbone,
                        m.source
                    )));
                }
                let name = hp
                    .file_name()
                    .unwrap_or_default()
                    .to_string_lossy()
                    .into_owned();
                Ok(Predictor {
                    source: format!("{}+head:{name}#{crc:08x}", m.source),
                    actions: h.actions.clone(),
                    head: Some(h),
                    model: m,
                })
            }
            None => {
                let actions = m
                    .declared_actions
                    .clone()
                    .unwrap_or_else(|| default_actions.to_vec());
                Ok(Predictor {
                    source: m.source.clone(),
                    actions,
                    head: None,
                    model: m,
                })
            }
        }
    }

    /// Action names, one output column each.
    pub fn actions(&self) -> &[String] {
        &self.actions
    }

    /// Model input `(width, height)`, pixels.
    pub fn input_size(&self) -> (usize, usize) {
        (self.model.input_hw.1, self.model.input_hw.0)
    }

    /// Backbone features `[n, d]` for already preprocessed images (`[n, 3, H, W]`).
    pub fn features(&mut self, input: Vec<f32>, n: usize) -> Result<(Vec<f32>, usize), BakeError> {
        let (h, w) = self.model.input_hw;
        self.model.run(input, n, h, w)
    }

    /// Compatibility `[n, |A|]` in `[0, 1]` for preprocessed images (`[n, 3, H, W]`).
    pub fn predict_preprocessed(
        &mut self,
        input: Vec<f32>,
        n: usize,
    ) -> Result<Vec<f32>, BakeError> {
        let (y, d) = self.features(input, n)?;
        let z = match &self.head {
            Some(h) => {
                if d != h.dim {
                    return Err(BakeError::Invalid(format!(
                        "the backbone gives {d} features, the head expects {}",
                        h.dim
                    )));
                }
                h.predict(&y)?
            }
            None => {
                if d != self.actions.len() {
                    return Err(BakeError::Invalid(format!(
                        "the model has {d} outputs for {} actions ({}); name its columns with \
                         ONNX metadata {ACTIONS_METADATA_KEY}=a,b,… or pass a head for a backbone",
                        self.actions.len(),
                        self.actions.join(",")
                    )));
                }
                y
            }
        };
        if let Some(v) = z.iter().find(|v| !(0.0..=1.0).contains(*v)) {
            return Err(BakeError::Invalid(format!(
                "the model output {v}, outside [0, 1] (contract a ends in a sigmoid)"
            )));
        }
        Ok(z)
    }

    /// Compatibility `[n, |A|]` for RGB8 images of `w × h` pixels laid out one after another.
    pub fn predict_rgb8(
        &mut self,
        pixels: &[u8],
        n: usize,
        w: usize,
        h: usize,
    ) -> Result<Vec<f32>, BakeError> {
        let input = preprocess_batch(pixels, n, (w, h), self.input_size())?;
        self.predict_preprocessed(input, n)
    }
}

/// Preprocesses `n` RGB8 images of `w × h`, one after another in `pixels`, into one input
/// batch `[n, 3, out_h, out_w]` ([`preprocess_rgb8`] each, in parallel).
pub fn preprocess_batch(
    pixels: &[u8],
    n: usize,
    (w, h): (usize, usize),
    (out_w, out_h): (usize, usize),
) -> Result<Vec<f32>, BakeError> {
    let size = w.checked_mul(h).and_then(|p| p.checked_mul(3));
    if n == 0 || w == 0 || h == 0 || size.and_then(|s| s.checked_mul(n)) != Some(pixels.len()) {
        return Err(BakeError::Invalid(format!(
            "{} bytes for {n} RGB8 images of {w}×{h}",
            pixels.len()
        )));
    }
    let mut input = vec![0.0f32; n * 3 * out_w * out_h];
    input
        .par_chunks_mut(3 * out_w * out_h)
        .zip(pixels.par_chunks(w * h * 3))
        .try_for_each(|(dst, src)| preprocess_rgb8(src, w, h, out_w, out_h, dst))?;
    Ok(input)
}

/// Settings of [`predict_scene`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PredictParams {
    /// Locations per finest-voxel footprint of each surface leaf (1..=64).
    pub images_per_voxel: u32,
    /// Images per model run.
    pub batch: usize,
    /// Side of the built-in renderer's images, pixels (resized to the model's input after);
    /// `0` renders at the model's input size up to [`DEFAULT_RENDER_SIDE`]; at most
    /// [`MAX_RENDER_SIDE`]. Flat-shaded label colours carry no detail a larger render would
    /// add, and rays cost.
    pub render_side: u32,
}

impl Default for PredictParams {
    fn default() -> Self {
        PredictParams {
            images_per_voxel: 2,
            batch: 64,
            render_side: 0,
        }
    }
}

/// Counts and timings of a [`predict_scene`] run.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct PredictStats {
    /// Location images evaluated.
    pub images: usize,
    /// Leaves that got a predicted value.
    pub leaves: usize,
    /// Wall time, seconds.
    pub seconds: f64,
    /// Of which inside the model, seconds.
    pub model_seconds: f64,
}

/// Replaces `scene`'s compatibility by the predictor's (paper section 4): samples locations in
/// every open surface leaf, predicts each ([`predict_samples`]) and averages per leaf (eq. 3).
/// `progress(fraction)` returning `false` cancels.
pub fn predict_scene(
    scene: &mut Scene,
    predictor: &mut Predictor,
    params: &PredictParams,
    progress: Option<&mut dyn FnMut(f32) -> bool>,
) -> Result<PredictStats, BakeError> {
    let all = 0..scene.octree().leaf_count() as LeafId;
    predict_scene_in(scene, predictor, params, all, progress)
}

/// Most images per model run.
const MAX_BATCH: usize = 4096;

/// [`predict_scene`] for the leaves `leaves` only (a share of a bake split by region,
/// [`Scene::share_leaf_range`]); the other leaves get 0. Each location is the one a whole
/// bake samples, predicted in the very batch a whole bake puts it in (the whole batches
/// around the share are run, at most two batches more than the share), so the share's
/// values are the whole bake's bit for bit however the runtime computes a batch.
pub fn predict_scene_in(
    scene: &mut Scene,
    predictor: &mut Predictor,
    params: &PredictParams,
    leaves: std::ops::Range<LeafId>,
    progress: Option<&mut dyn FnMut(f32) -> bool>,
) -> Result<PredictStats, BakeError> {
    let t0 = std::time::Instant::now();
    // Sampled over the whole scene (a location's camera heading follows its index among all
    // locations), in leaf order, then cut to the share's run.
    let all = sample_locations(scene, params.images_per_voxel)?;
    let lo = all.partition_point(|s| s.leaf < leaves.start);
    let hi = all.partition_point(|s| s.leaf < leaves.end);
    let b = params.batch.clamp(1, MAX_BATCH);
    let (run_lo, run_hi) = (
        (lo / b) * b,
        hi.div_ceil(b).saturating_mul(b).min(all.len()),
    );
    let (run_values, model_seconds) =
        predict_samples(scene, predictor, &all[run_lo..run_hi], params, progress)?;
    let actions = predictor.actions().to_vec();
    let a = actions.len();
    let values = run_values[(lo - run_lo) * a..(hi - run_lo) * a].to_vec();
    let samples = &all[lo..hi];
    let leaf_of: Vec<LeafId> = samples.iter().map(|s| s.leaf).collect();
    let z = average_per_leaf(
        scene.octree().leaf_count(),
        actions.len(),
        &leaf_of,
        &values,
    )?;
    let mut leaves = leaf_of;
    leaves.dedup();
    scene.set_compatibility(actions, &z, predictor.source.clone())?;
    Ok(PredictStats {
        images: samples.len(),
        leaves: leaves.len(),
        seconds: t0.elapsed().as_secs_f64(),
        model_seconds,
    })
}

/// Compatibility `[samples, |A|]` of each location: rendered with the built-in renderer,
/// preprocessed and run through the model in batches of `params.batch`; the next batch is
/// rendered on another thread while the model runs the current one. Returns the values and
/// the seconds spent in the model.
pub fn predict_samples(
    scene: &Scene,
    predictor: &mut Predictor,
    samples: &[LocationSample],
    params: &PredictParams,
    mut progress: Option<&mut dyn FnMut(f32) -> bool>,
) -> Result<(Vec<f32>, f64), BakeError> {
    if params.render_side > MAX_RENDER_SIDE {
        return Err(BakeError::Invalid(format!(
            "render side {} px: at most {MAX_RENDER_SIDE} (0: the model's input size, up to {DEFAULT_RENDER_SIDE})",
            params.render_side
        )));
    }
    let input_size = predictor.input_size();
    let side = |s: usize| match params.render_side {
        0 => s.min(DEFAULT_RENDER_SIDE as usize),
        r => r as usize,
    };
    let render = (side(input_size.0), side(input_size.1));
    let batch = params.batch.clamp(1, MAX_BATCH);
    let mut values = Vec::with_capacity(samples.len() * predictor.actions().len());
    let mut model_seconds = 0.0;
    let produce = |chunk: &[LocationSample]| -> Result<Vec<f32>, BakeError> {
        let (rw, rh) = render;
        let mut pixels = vec![0u8; chunk.len() * rw * rh * 3];
        pixels
            .par_chunks_mut(rw * rh * 3)
            .zip(chunk.par_iter())
            .try_for_each(|(img, s)| render_location(scene, s, rw as u32, rh as u32, img))?;
        preprocess_batch(&pixels, chunk.len(), render, input_size)
    };
    std::thread::scope(|sc| -> Result<(), BakeError> {
        // One batch ahead is enough to keep the model busy.
        let (tx, rx) = std::sync::mpsc::sync_channel::<Result<(Vec<f32>, usize), BakeError>>(1);
        sc.spawn(move || {
            for c in samples.chunks(batch) {
                if tx.send(produce(c).map(|input| (input, c.len()))).is_err() {
                    break; // the consumer stopped (error or cancel)
                }
            }
        });
        let mut done = 0usize;
        for batch in rx {
            let (input, n) = batch?;
            let t = std::time::Instant::now();
            values.extend(predictor.predict_preprocessed(input, n)?);
            model_seconds += t.elapsed().as_secs_f64();
            done += n;
            if let Some(p) = progress.as_mut()
                && !p(done as f32 / samples.len().max(1) as f32)
            {
                return Err(BakeError::Cancelled);
            }
        }
        Ok(())
    })?;
    Ok((values, model_seconds))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bake::head::TrainParams;

    fn fixtures() -> PathBuf {
        Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures")
    }

    fn reference() -> serde_json::Value {
        serde_json::from_str(&std::fs::read_to_string(fixtures().join("reference.json")).unwrap())
            .unwrap()
    }

    fn floats(v: &serde_json::Value) -> Vec<f32> {
        v.as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_f64().unwrap() as f32)
            .collect()
    }

    #[test]
    fn both_contracts_match_the_fixture_scripts_numpy_outputs() {
        let r = reference();
        let x = floats(&r["input"]);
        for (file, key, d) in [
            ("predictor.onnx", "compat", 5),
            ("backbone.onnx", "features", 16),
        ] {
            let mut m = Model::load(&fixtures().join(file), None).expect(
                "ONNX Runtime: ./test.sh installs onnxruntime==1.31.1 and sets ORT_DYLIB_PATH",
            );
            let (y, dd) = m.run(x.clone(), 4, 8, 8).unwrap();
            assert_eq!(dd, d);
            let want = floats(&r[key]);
            let worst = y
                .iter()
                .zip(&want)
                .map(|(a, b)| (a - b).abs())
                .fold(0.0f32, f32::max);
            assert!(worst < 1e-5, "{file}: max deviation {worst}");
            assert!(m.source.starts_with(&format!("model:{file}#")));
        }
    }

    #[test]
    fn a_missing_runtime_or_model_is_a_clear_error() {
        let e = Model::load(
            &fixtures().join("predictor.onnx"),
            Some(Path::new("/nonexistent/libonnxruntime.so")),
        )
        .err()
        .unwrap();
        assert!(
            e.to_string().contains("/nonexistent/libonnxruntime.so"),
            "{e}"
        );
        let e = Model::load(Path::new("/nonexistent/model.onnx"), None)
            .err()
            .unwrap();
        assert!(
            e.to_string().contains("model.onnx") || e.to_string().contains("ORT_DYLIB_PATH"),
            "{e}"
        );
    }

    /// 8×8 RGB8 images: class 0 reddish, class 1 bluish, with per-pixel noise.
    fn two_classes(n: usize, seed: u64) -> (Vec<u8>, Vec<f32>) {
        use rand::{RngExt, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let (mut px, mut t) = (Vec::new(), Vec::new());
        for i in 0..n {
            let c = i % 2;
            for _ in 0..64 {
                let base: [f32; 3] = if c == 0 {
                    [170.0, 90.0, 80.0]
                } else {
                    [80.0, 100.0, 170.0]
                };
                for b in base {
                    px.push((b + rng.random_range(-60.0..60.0f32)).clamp(0.0, 255.0) as u8);
                }
            }
            t.extend(if c == 0 { [1.0, 0.0] } else { [0.0, 1.0] });
        }
        (px, t)
    }

    #[test]
    fn the_head_on_the_fixture_backbone_separates_two_synthetic_image_classes() {
        let mut m = Model::load(&fixtures().join("backbone.onnx"), None).unwrap();
        let mut features = |px: &[u8], n: usize| {
            let x = preprocess_batch(px, n, (8, 8), (8, 8)).unwrap();
            m.run(x, n, 8, 8).unwrap()
        };
        let (px, t) = two_classes(120, 1);
        let (f, d) = features(&px, 120);
        assert_eq!(d, 16);
        let actions = vec!["swim".to_string(), "sit".to_string()];
        let mut head =
            Head::from_prototypes("model:backbone.onnx#0".into(), actions, &f, d, &t).unwrap();
        let r = head.fine_tune(&f, &t, &TrainParams::default()).unwrap();
        assert!(r.bce_final < r.bce_initial, "{r:?}");
        let (px2, t2) = two_classes(60, 2);
        let (g, _) = features(&px2, 60);
        let p = head.predict(&g).unwrap();
        let right = p
            .chunks(2)
            .zip(t2.chunks(2))
            .filter(|(p, t)| (p[0] > 0.5) == (t[0] > 0.5) && (p[1] > 0.5) == (t[1] > 0.5))
            .count();
        assert!(right >= 57, "{right} of 60 held-out images right; {r:?}");
    }

    #[test]
    fn predicting_a_scene_averages_each_leafs_own_rendered_locations() {
        use crate::bake::procedural::{Preset, generate};
        use crate::bake::sampling::is_sampled;
        use crate::bake::{BakeParams, bake};
        let mut scene = bake(&generate(Preset::Small, 1), &BakeParams::default(), None).unwrap();
        let actions = scene.actions().to_vec();
        let mut p =
            Predictor::load(&fixtures().join("predictor.onnx"), None, None, &actions).unwrap();
        assert_eq!(p.input_size(), (8, 8));
        let params = PredictParams {
            images_per_voxel: 2,
            batch: 7, // not a divisor of the location count: the last batch is partial
            render_side: 16,
        };
        let samples = sample_locations(&scene, 2).unwrap();
        // A render side past the limit is refused before anything is allocated from it.
        for side in [MAX_RENDER_SIDE + 1, 100_000, u32::MAX] {
            let big = PredictParams {
                render_side: side,
                ..params
            };
            let e = predict_scene(&mut scene, &mut p, &big, None).unwrap_err();
            assert!(e.to_string().contains("render side"), "{e}");
        }
        let stats = predict_scene(&mut scene, &mut p, &params, None).unwrap();
        assert_eq!(stats.images, samples.len());
        assert!(scene.compat_source().starts_with("model:predictor.onnx#"));
        // Leaf by leaf, independently: render its locations, predict one image at a time, mean.
        let o = scene.octree();
        let mut checked = 0;
        for leaf in (0..o.leaf_count() as LeafId).step_by(97) {
            let mine: Vec<&LocationSample> = samples.iter().filter(|s| s.leaf == leaf).collect();
            if !is_sampled(&scene, leaf) {
                assert!(mine.is_empty());
                assert!((0..actions.len()).all(|a| scene.compatibility(leaf, a) == 0.0));
                continue;
            }
            let mut mean = vec![0.0f32; actions.len()];
            for s in &mine {
                let mut img = vec![0u8; 16 * 16 * 3];
                render_location(&scene, s, 16, 16, &mut img).unwrap();
                let z = p.predict_rgb8(&img, 1, 16, 16).unwrap();
                for (m, v) in mean.iter_mut().zip(z) {
                    *m += v / mine.len() as f32;
                }
            }
            for (a, m) in mean.iter().enumerate() {
                let got = scene.compatibility(leaf, a);
                assert!(
                    (got - m).abs() <= 0.5 / 255.0 + 1e-5,
                    "leaf {leaf} action {a}: {got} vs {m}"
                );
            }
            checked += 1;
        }
        assert!(checked > 10, "{checked} surface leaves checked");
    }

    #[test]
    fn a_model_whose_outputs_do_not_match_the_actions_is_a_clear_error() {
        let three: Vec<String> = ["a", "b", "c"].map(String::from).to_vec();
        let mut p =
            Predictor::load(&fixtures().join("predictor.onnx"), None, None, &three).unwrap();
        let e = p
            .predict_rgb8(&[0u8; 8 * 8 * 3], 1, 8, 8)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("5 outputs") && e.contains(ACTIONS_METADATA_KEY),
            "{e}"
        );
        // A backbone with no head: its 16 features are not 5 compatibilities.
        let five: Vec<String> = crate::scene::labels::DEFAULT_ACTIONS
            .map(String::from)
            .to_vec();
        let mut b = Predictor::load(&fixtures().join("backbone.onnx"), None, None, &five).unwrap();
        assert!(b.predict_rgb8(&[0u8; 192], 1, 8, 8).is_err());
        // A head trained on another backbone is refused.
        let dir = std::env::temp_dir().join(format!("dp-pred-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let h = Head::from_prototypes(
            "model:other.onnx#1".into(),
            vec!["a".into()],
            &[1.0; 16],
            16,
            &[1.0],
        )
        .unwrap();
        h.save(&dir.join("h.json")).unwrap();
        let e = Predictor::load(
            &fixtures().join("backbone.onnx"),
            Some(&dir.join("h.json")),
            None,
            &five,
        )
        .err()
        .unwrap()
        .to_string();
        assert!(e.contains("other.onnx"), "{e}");
        std::fs::remove_dir_all(&dir).ok();
    }

    #[test]
    fn a_full_models_action_names_come_from_its_metadata() {
        let five: Vec<String> = crate::scene::labels::DEFAULT_ACTIONS
            .map(String::from)
            .to_vec();
        let mut named =
            Predictor::load(&fixtures().join("predictor_named.onnx"), None, None, &five).unwrap();
        assert_eq!(named.actions(), ["rest", "graze", "perch", "nap", "wade"]);
        let mut plain =
            Predictor::load(&fixtures().join("predictor.onnx"), None, None, &five).unwrap();
        assert_eq!(plain.actions(), five.as_slice());
        let img: Vec<u8> = (0..8 * 8 * 3).map(|i| (i * 37 % 256) as u8).collect();
        assert_eq!(
            named.predict_rgb8(&img, 1, 8, 8).unwrap(),
            plain.predict_rgb8(&img, 1, 8, 8).unwrap()
        );
    }
}
