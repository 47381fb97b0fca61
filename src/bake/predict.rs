//! The learned location-compatibility predictor on ONNX Runtime (cargo feature `onnx`).
//!
//! Model contract (a), a full predictor: input `image` float32 `[N, 3, H, W]` (ImageNet-normalised
//! RGB), output `[N, |A|]` in `[0, 1]`. Contract (b), a backbone: output `[N, d]` features. The
//! ONNX Runtime library is loaded at run time from an explicit path or `ORT_DYLIB_PATH`
//! (`load-dynamic`: nothing is downloaded at build time); a missing or incompatible library is
//! an error with the path in it.

use crate::scene::SceneError;
use ort::session::Session;
use ort::value::Tensor;
use std::path::{Path, PathBuf};

fn ort_err(what: &str, e: impl std::fmt::Display) -> SceneError {
    SceneError::Invalid(format!("ONNX Runtime: {what}: {e}"))
}

/// Where the ONNX Runtime shared library is: `explicit`, else `ORT_DYLIB_PATH`.
pub fn runtime_library(explicit: Option<&Path>) -> Result<PathBuf, SceneError> {
    let p = match explicit {
        Some(p) => p.to_path_buf(),
        None => std::env::var_os("ORT_DYLIB_PATH").map(PathBuf::from).ok_or_else(|| {
            SceneError::Invalid("ONNX Runtime not found: pass --ort-lib PATH or set ORT_DYLIB_PATH to libonnxruntime".into())
        })?,
    };
    if !p.is_file() {
        return Err(SceneError::Invalid(format!(
            "ONNX Runtime library {} does not exist",
            p.display()
        )));
    }
    Ok(p)
}

/// A loaded ONNX model of either contract.
pub struct Model {
    session: Session,
    input: String,
    /// Provenance recorded in baked scenes: `model:<file>#<crc32 of the bytes>`.
    pub source: String,
}

impl Model {
    /// Loads `model` with the ONNX Runtime library at `ort_lib` (or `ORT_DYLIB_PATH`).
    pub fn load(model: &Path, ort_lib: Option<&Path>) -> Result<Model, SceneError> {
        let lib = runtime_library(ort_lib)?;
        let bytes = std::fs::read(model).map_err(|e| SceneError::Io {
            op: "reading",
            path: model.to_path_buf(),
            source: e,
        })?;
        // ONNX Runtime allows one environment per process: made on first use, shared after.
        static ENV: parking_lot::Mutex<Option<(PathBuf, ort::environment::Environment)>> =
            parking_lot::Mutex::new(None);
        let mut g = ENV.lock();
        if g.is_none() {
            let env = ort::init_from(&lib)
                .map_err(|e| ort_err(&format!("loading {}", lib.display()), e))?
                .build()
                .map_err(|e| ort_err("creating the environment", e))?;
            *g = Some((lib.clone(), env));
        }
        let (loaded, env) = g.as_ref().expect("set above");
        if *loaded != lib {
            return Err(SceneError::Invalid(format!(
                "ONNX Runtime is already loaded from {} in this process; cannot switch to {}",
                loaded.display(),
                lib.display()
            )));
        }
        let session = Session::builder(env)
            .map_err(|e| ort_err("session builder", e))?
            .commit_from_memory(&bytes)
            .map_err(|e| ort_err(&format!("loading model {}", model.display()), e))?;
        let input = session
            .inputs()
            .first()
            .map(|i| i.name().to_string())
            .ok_or_else(|| ort_err("model", "no inputs"))?;
        let name = model
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        Ok(Model {
            session,
            input,
            source: format!("model:{name}#{:08x}", crc32fast::hash(&bytes)),
        })
    }

    /// Runs a batch of `n` images laid out `[n, 3, h, w]`; returns `[n, outputs]` row-major and
    /// the number of outputs per image.
    pub fn run(
        &mut self,
        images: &[f32],
        n: usize,
        h: usize,
        w: usize,
    ) -> Result<(Vec<f32>, usize), SceneError> {
        if images.len() != n * 3 * h * w || n == 0 {
            return Err(SceneError::Invalid(format!(
                "{} floats for {n} images of 3×{h}×{w}",
                images.len()
            )));
        }
        let t = Tensor::from_array(([n, 3, h, w], images.to_vec()))
            .map_err(|e| ort_err("input tensor", e))?;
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

#[cfg(test)]
mod tests {
    use super::*;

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
            let (y, dd) = m.run(&x, 4, 8, 8).unwrap();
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
}
