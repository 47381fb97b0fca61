//! The prototype head of the few-shot predictor (paper eq. 1–2) over a backbone's features:
//! weights initialised from each action's mean feature, then fine-tuned as a multi-label
//! logistic regression (binary cross-entropy). Pure Rust; saved as a small JSON file.
//!
//! Features are L2-normalised before the head, so a prototype's score is a cosine similarity
//! (the usual form of prototype classifiers; raw ReLU features would make every score large
//! and positive and every sigmoid saturate at 1).

use crate::bake::BakeError;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// `format` field of a head file.
pub const HEAD_FORMAT: &str = "dragonpath-head";
/// `version` field of a head file this build reads and writes.
pub const HEAD_VERSION: u32 = 1;
/// Scale of the initial weights: cosine similarities in `[-1, 1]` become logits in `[-s, s]`.
pub const INIT_SCALE: f32 = 10.0;

/// A trained head: `Z_a(I) = σ(w_a · f̂(I) + b_a)` with `f̂` the unit-length feature.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Head {
    /// Always [`HEAD_FORMAT`].
    pub format: String,
    /// Always [`HEAD_VERSION`].
    pub version: u32,
    /// Provenance of the backbone it was trained on (`model:<file>#<crc32>`).
    pub backbone: String,
    /// Action names, one output each.
    pub actions: Vec<String>,
    /// Feature length `d`.
    pub dim: usize,
    /// `|A| × d` weights, action-major.
    pub weights: Vec<f32>,
    /// `|A|` biases.
    pub bias: Vec<f32>,
}

/// Training settings for [`Head::train`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TrainParams {
    /// Full-batch Adam steps.
    pub epochs: u32,
    /// Adam step size.
    pub learning_rate: f32,
    /// L2 penalty on the weights.
    pub weight_decay: f32,
}

impl Default for TrainParams {
    fn default() -> Self {
        TrainParams {
            epochs: 300,
            learning_rate: 0.05,
            weight_decay: 1e-4,
        }
    }
}

/// Binary cross-entropy before and after fine-tuning, mean over images and actions.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct TrainReport {
    /// BCE of the prototype initialisation (eq. 1–2).
    pub bce_initial: f32,
    /// BCE after fine-tuning.
    pub bce_final: f32,
}

fn normalised(f: &[f32]) -> Vec<f32> {
    let n = f.iter().map(|x| x * x).sum::<f32>().sqrt().max(1e-12);
    f.iter().map(|x| x / n).collect()
}

fn sigmoid(x: f32) -> f32 {
    1.0 / (1.0 + (-x).exp())
}

impl Head {
    fn check_features(&self, features: &[f32]) -> Result<usize, BakeError> {
        if self.dim == 0 || !features.len().is_multiple_of(self.dim) {
            return Err(BakeError::Invalid(format!(
                "{} feature values are not whole vectors of {} (the head's feature length)",
                features.len(),
                self.dim
            )));
        }
        Ok(features.len() / self.dim)
    }

    /// Compatibility `[n, |A|]` in `[0, 1]` for `n` feature vectors laid out `[n, d]`.
    pub fn predict(&self, features: &[f32]) -> Result<Vec<f32>, BakeError> {
        let n = self.check_features(features)?;
        let a = self.actions.len();
        let mut out = Vec::with_capacity(n * a);
        for f in features.chunks(self.dim) {
            let f = normalised(f);
            for k in 0..a {
                let w = &self.weights[k * self.dim..(k + 1) * self.dim];
                let z = w.iter().zip(&f).map(|(w, x)| w * x).sum::<f32>() + self.bias[k];
                out.push(sigmoid(z));
            }
        }
        Ok(out)
    }

    /// Mean binary cross-entropy of the head on features `[n, d]` against 0/1 `targets [n, |A|]`.
    pub fn bce(&self, features: &[f32], targets: &[f32]) -> Result<f32, BakeError> {
        let p = self.predict(features)?;
        if p.len() != targets.len() {
            return Err(BakeError::Invalid("one target per image and action".into()));
        }
        let eps = 1e-7;
        let s: f64 = p
            .iter()
            .zip(targets)
            .map(|(p, t)| {
                let p = f64::from(p.clamp(eps, 1.0 - eps));
                let t = f64::from(*t);
                -(t * p.ln() + (1.0 - t) * (1.0 - p).ln())
            })
            .sum();
        Ok((s / p.len().max(1) as f64) as f32)
    }

    /// Eq. 1–2: each action's weight is its prototype — the mean (unit) feature of the images
    /// labelled with it — scaled by [`INIT_SCALE`]; the bias puts the decision halfway between
    /// the mean score of its images and of the others. `targets` is `[n, |A|]` of 0/1.
    pub fn from_prototypes(
        backbone: String,
        actions: Vec<String>,
        features: &[f32],
        dim: usize,
        targets: &[f32],
    ) -> Result<Head, BakeError> {
        let a = actions.len();
        if dim == 0 || a == 0 || !features.len().is_multiple_of(dim) {
            return Err(BakeError::Invalid(format!(
                "{} feature values for feature length {dim} and {a} actions",
                features.len()
            )));
        }
        let n = features.len() / dim;
        if targets.len() != n * a {
            return Err(BakeError::Invalid(format!(
                "{} targets for {n} images × {a} actions",
                targets.len()
            )));
        }
        let unit: Vec<Vec<f32>> = features.chunks(dim).map(normalised).collect();
        let mut weights = vec![0.0f32; a * dim];
        let mut bias = vec![0.0f32; a];
        for k in 0..a {
            let pos: Vec<usize> = (0..n).filter(|&i| targets[i * a + k] > 0.5).collect();
            if pos.is_empty() {
                return Err(BakeError::Invalid(format!(
                    "action {:?} has no labelled image",
                    actions[k]
                )));
            }
            let mut mu = vec![0.0f32; dim];
            for &i in &pos {
                for (m, x) in mu.iter_mut().zip(&unit[i]) {
                    *m += x / pos.len() as f32;
                }
            }
            let mu = normalised(&mu);
            let score = |i: usize| mu.iter().zip(&unit[i]).map(|(m, x)| m * x).sum::<f32>();
            let mean = |ids: &mut dyn Iterator<Item = usize>| {
                let (s, c) = ids.fold((0.0, 0), |(s, c), i| (s + score(i), c + 1));
                (c > 0).then(|| s / c as f32)
            };
            let mp = mean(&mut pos.iter().copied()).expect("non-empty");
            let mn = mean(&mut (0..n).filter(|&i| targets[i * a + k] <= 0.5)).unwrap_or(mp - 0.2);
            for (w, m) in weights[k * dim..(k + 1) * dim].iter_mut().zip(&mu) {
                *w = INIT_SCALE * m;
            }
            bias[k] = -INIT_SCALE * 0.5 * (mp + mn);
        }
        Ok(Head {
            format: HEAD_FORMAT.into(),
            version: HEAD_VERSION,
            backbone,
            actions,
            dim,
            weights,
            bias,
        })
    }

    /// Fine-tunes weights and biases by full-batch Adam on the mean BCE (+ L2 on the weights).
    pub fn fine_tune(
        &mut self,
        features: &[f32],
        targets: &[f32],
        p: &TrainParams,
    ) -> Result<TrainReport, BakeError> {
        let bce_initial = self.bce(features, targets)?;
        let n = self.check_features(features)?;
        let (a, d) = (self.actions.len(), self.dim);
        let unit: Vec<f32> = features.chunks(d).flat_map(normalised).collect();
        let m_total = (n * a) as f32;
        let np = self.weights.len() + a;
        let (mut m1, mut m2) = (vec![0.0f32; np], vec![0.0f32; np]);
        let (b1, b2, eps) = (0.9f32, 0.999f32, 1e-8f32);
        let mut grad = vec![0.0f32; np];
        for step in 1..=p.epochs {
            grad.iter_mut().for_each(|g| *g = 0.0);
            for i in 0..n {
                let f = &unit[i * d..(i + 1) * d];
                for k in 0..a {
                    let w = &self.weights[k * d..(k + 1) * d];
                    let z = w.iter().zip(f).map(|(w, x)| w * x).sum::<f32>() + self.bias[k];
                    // d BCE / d z = σ(z) − t.
                    let e = (sigmoid(z) - targets[i * a + k]) / m_total;
                    for (g, x) in grad[k * d..(k + 1) * d].iter_mut().zip(f) {
                        *g += e * x;
                    }
                    grad[a * d + k] += e;
                }
            }
            for (g, w) in grad[..a * d].iter_mut().zip(&self.weights) {
                *g += p.weight_decay * w;
            }
            let (c1, c2) = (1.0 - b1.powi(step as i32), 1.0 - b2.powi(step as i32));
            for j in 0..np {
                m1[j] = b1 * m1[j] + (1.0 - b1) * grad[j];
                m2[j] = b2 * m2[j] + (1.0 - b2) * grad[j] * grad[j];
                let delta = p.learning_rate * (m1[j] / c1) / ((m2[j] / c2).sqrt() + eps);
                if j < a * d {
                    self.weights[j] -= delta;
                } else {
                    self.bias[j - a * d] -= delta;
                }
            }
        }
        Ok(TrainReport {
            bce_initial,
            bce_final: self.bce(features, targets)?,
        })
    }

    /// Reads and checks a head file.
    pub fn load(path: &Path) -> Result<Head, BakeError> {
        Head::load_hashed(path).map(|(h, _)| h)
    }

    /// [`Head::load`], also giving the CRC-32 of the file's bytes (for provenance).
    pub fn load_hashed(path: &Path) -> Result<(Head, u32), BakeError> {
        let bytes = std::fs::read(path).map_err(|e| BakeError::Io {
            op: "reading",
            path: path.to_path_buf(),
            source: e,
        })?;
        let bad = |m: String| BakeError::Invalid(format!("{}: {m}", path.display()));
        let h: Head =
            serde_json::from_slice(&bytes).map_err(|e| bad(format!("not a head file: {e}")))?;
        if h.format != HEAD_FORMAT {
            return Err(bad(format!(
                "format {:?}, expected {HEAD_FORMAT:?}",
                h.format
            )));
        }
        if h.version != HEAD_VERSION {
            return Err(bad(format!(
                "head version {}, this build reads {HEAD_VERSION}",
                h.version
            )));
        }
        if h.dim == 0
            || h.actions.is_empty()
            || h.weights.len() != h.actions.len() * h.dim
            || h.bias.len() != h.actions.len()
        {
            return Err(bad(format!(
                "{} weights and {} biases for {} actions × feature length {}",
                h.weights.len(),
                h.bias.len(),
                h.actions.len(),
                h.dim
            )));
        }
        if h.weights.iter().chain(&h.bias).any(|v| !v.is_finite()) {
            return Err(bad("a weight is not a finite number".into()));
        }
        Ok((h, crc32fast::hash(&bytes)))
    }

    /// Writes the head as JSON (atomically: a temporary file renamed into place).
    pub fn save(&self, path: &Path) -> Result<(), BakeError> {
        let io = |e| BakeError::Io {
            op: "writing",
            path: path.to_path_buf(),
            source: e,
        };
        let tmp = path.with_extension(format!("tmp{}", std::process::id()));
        std::fs::write(&tmp, serde_json::to_vec_pretty(self).expect("serialisable")).map_err(io)?;
        std::fs::rename(&tmp, path).map_err(io)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// Two overlapping Gaussian clusters in 8-D; class 0 → action 0, class 1 → action 1.
    fn clusters(n: usize, seed: u64) -> (Vec<f32>, Vec<f32>) {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let (mut f, mut t) = (Vec::new(), Vec::new());
        for i in 0..n {
            let c = i % 2;
            for j in 0..8 {
                let centre = if j == c { 1.0 } else { 0.3 };
                f.push(centre + 0.35 * (rng.random::<f32>() - 0.5) * 2.0);
            }
            t.extend(if c == 0 { [1.0, 0.0] } else { [0.0, 1.0] });
        }
        (f, t)
    }

    #[test]
    fn fine_tuning_lowers_the_bce_of_the_prototype_head() {
        let (f, t) = clusters(200, 1);
        let mut h =
            Head::from_prototypes("test".into(), vec!["a".into(), "b".into()], &f, 8, &t).unwrap();
        let r = h.fine_tune(&f, &t, &TrainParams::default()).unwrap();
        assert!(r.bce_final < 0.8 * r.bce_initial, "{r:?}");
        let (g, u) = clusters(100, 2);
        let p = h.predict(&g).unwrap();
        let right = p
            .chunks(2)
            .zip(u.chunks(2))
            .filter(|(p, u)| (p[0] > 0.5) == (u[0] > 0.5) && (p[1] > 0.5) == (u[1] > 0.5))
            .count();
        assert!(right >= 95, "{right} of 100 held-out images right");
    }

    #[test]
    fn prototypes_need_an_image_per_action_and_matching_sizes() {
        let (f, t) = clusters(10, 1);
        let only_a: Vec<f32> = t.chunks(2).flat_map(|_| [1.0, 0.0]).collect();
        let e = Head::from_prototypes("x".into(), vec!["a".into(), "b".into()], &f, 8, &only_a);
        assert!(e.unwrap_err().to_string().contains("\"b\""));
        assert!(Head::from_prototypes("x".into(), vec!["a".into()], &f, 8, &t).is_err());
        assert!(Head::from_prototypes("x".into(), vec!["a".into()], &f, 7, &t).is_err());
    }

    #[test]
    fn a_head_file_round_trips_and_bad_files_are_errors_naming_the_file() {
        let (f, t) = clusters(20, 3);
        let h = Head::from_prototypes("m".into(), vec!["a".into(), "b".into()], &f, 8, &t).unwrap();
        let dir = std::env::temp_dir().join(format!("dp-head-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("head.json");
        h.save(&p).unwrap();
        assert_eq!(Head::load(&p).unwrap(), h);
        let mut v: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(&p).unwrap()).unwrap();
        v["weights"].as_array_mut().unwrap().pop();
        std::fs::write(&p, v.to_string()).unwrap();
        let e = Head::load(&p).unwrap_err().to_string();
        assert!(e.contains("head.json") && e.contains("weights"), "{e}");
        std::fs::write(&p, "{").unwrap();
        assert!(Head::load(&p).is_err());
        v["version"] = 99.into();
        std::fs::write(&p, v.to_string()).unwrap();
        assert!(Head::load(&p).unwrap_err().to_string().contains("version"));
        std::fs::remove_dir_all(&dir).ok();
    }
}
