//! Per-frame diagnostics beside the frames: `--metrics FILE.jsonl` (one JSON object per output
//! frame) and `--export-particles DIR` (one CSV of the particles per output frame).

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use serde_json::{Map, Value};

use super::OutputError;
use super::png::prepare_folder;
use crate::sim::Simulation;

/// Writes one JSON line per frame; flushed per line, so a run stopped early leaves a valid
/// (shorter) file.
pub struct MetricsWriter {
    path: PathBuf,
    out: BufWriter<File>,
}

impl MetricsWriter {
    pub fn create(path: &Path) -> Result<MetricsWriter, OutputError> {
        if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir).map_err(|cause| OutputError::Write {
                path: dir.to_path_buf(),
                cause,
            })?;
        }
        let file = File::create(path).map_err(|cause| OutputError::Write {
            path: path.to_path_buf(),
            cause,
        })?;
        Ok(MetricsWriter {
            path: path.to_path_buf(),
            out: BufWriter::new(file),
        })
    }

    /// `frame`, `time`, `particles`, then the simulation's own keys. Non-finite numbers are
    /// written as null (JSON has no NaN).
    pub fn write(&mut self, frame: u64, sim: &dyn Simulation) -> Result<(), OutputError> {
        let mut m = Map::new();
        m.insert("frame".into(), frame.into());
        m.insert("time".into(), number(sim.time()));
        m.insert("particles".into(), sim.counters().particles.into());
        for (k, v) in sim.metrics() {
            m.insert(k.into(), number(v));
        }
        let err = |cause| OutputError::Write {
            path: self.path.clone(),
            cause,
        };
        serde_json::to_writer(&mut self.out, &Value::Object(m)).map_err(|e| err(e.into()))?;
        self.out.write_all(b"\n").map_err(err)?;
        self.out.flush().map_err(err)
    }
}

fn number(x: f64) -> Value {
    serde_json::Number::from_f64(x).map_or(Value::Null, Value::Number)
}

/// `DIR/frame_00000.csv` per frame, written under a temporary name and renamed.
pub struct ParticleExport {
    dir: PathBuf,
}

impl ParticleExport {
    pub fn create(dir: &Path) -> Result<ParticleExport, OutputError> {
        prepare_folder(dir)?;
        Ok(ParticleExport {
            dir: dir.to_path_buf(),
        })
    }

    pub fn write(&self, frame: u64, sim: &dyn Simulation) -> Result<(), OutputError> {
        let name = format!("frame_{frame:05}.csv");
        let path = self.dir.join(&name);
        let tmp = self.dir.join(format!(".{name}.tmp"));
        let err = |cause, p: &Path| OutputError::Write {
            path: p.to_path_buf(),
            cause,
        };
        let file = File::create(&tmp).map_err(|e| err(e, &tmp))?;
        let mut w = BufWriter::new(file);
        let written = sim
            .export_csv(&mut w)
            .unwrap_or_else(|| {
                Err(std::io::Error::other(
                    "this simulation has no SPH particles to export",
                ))
            })
            .and_then(|_| w.flush());
        if let Err(e) = written {
            let _ = std::fs::remove_file(&tmp);
            return Err(err(e, &path));
        }
        drop(w);
        std::fs::rename(&tmp, &path).map_err(|e| err(e, &path))
    }
}
