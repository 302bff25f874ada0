//! Per-frame diagnostics beside the frames: `--metrics FILE.jsonl` (one JSON object per output
//! frame) and `--export-particles DIR` (a CSV and/or VTK file of the particles per output frame).

use std::fs::File;
use std::io::Write;
use std::path::{Path, PathBuf};

use serde_json::{Map, Value};

use super::png::prepare_folder;
use super::{OutputError, atomic};
use crate::measure::{Metrics, ParticleFields};

/// The frame a metrics line is of; `None` for a half-written or foreign line.
fn frame_of_line(line: &str) -> Option<u64> {
    serde_json::from_str::<Value>(line)
        .ok()?
        .get("frame")?
        .as_u64()
}

/// Writes one JSON line per frame, each with one write, so a run stopped early leaves a valid
/// (shorter) file; a line that fails part-way (a full disk) is cut off again.
pub struct MetricsWriter {
    path: PathBuf,
    out: File,
    /// Bytes of the file that are whole lines.
    whole: u64,
    line: Vec<u8>,
}

impl MetricsWriter {
    pub fn create(path: &Path) -> Result<MetricsWriter, OutputError> {
        MetricsWriter::start(path, "")
    }

    /// The frame numbers of the complete lines of an earlier run's file (none if it is missing).
    pub fn frames_in(path: &Path) -> std::collections::HashSet<u64> {
        std::fs::read_to_string(path)
            .unwrap_or_default()
            .lines()
            .filter_map(frame_of_line)
            .collect()
    }

    /// Continue the file of an earlier run: its lines for the frames `keep` accepts are kept (a
    /// later or half-written line of a killed run is dropped), new ones are appended. The kept
    /// lines replace the file atomically, so a kill at any moment loses none of them.
    pub fn resume(path: &Path, keep: impl Fn(u64) -> bool) -> Result<MetricsWriter, OutputError> {
        let kept: String = std::fs::read_to_string(path)
            .unwrap_or_default()
            .lines()
            .filter(|line| frame_of_line(line).is_some_and(&keep))
            .map(|line| format!("{line}\n"))
            .collect();
        MetricsWriter::start(path, &kept)
    }

    /// Put a file of the `kept` lines in place, then append to it: each new line is flushed on
    /// its own, so a kill leaves every line before it.
    fn start(path: &Path, kept: &str) -> Result<MetricsWriter, OutputError> {
        atomic::write_bytes(path, kept.as_bytes())?;
        let file = std::fs::OpenOptions::new()
            .append(true)
            .open(path)
            .map_err(|cause| OutputError::Write {
                path: path.to_path_buf(),
                cause,
            })?;
        Ok(MetricsWriter {
            path: path.to_path_buf(),
            out: file,
            whole: kept.len() as u64,
            line: Vec::new(),
        })
    }

    /// `frame`, `time`, `particles`, then the simulation's own keys. Non-finite numbers are
    /// written as null (JSON has no NaN).
    pub fn write(&mut self, frame: u64, metrics: &Metrics) -> Result<(), OutputError> {
        let mut m = Map::new();
        m.insert("frame".into(), frame.into());
        m.insert("time".into(), number(metrics.time));
        m.insert("particles".into(), metrics.particles.into());
        for &(k, v) in &metrics.values {
            m.insert(k.into(), number(v));
        }
        self.line.clear();
        serde_json::to_writer(&mut self.line, &Value::Object(m))
            .expect("a JSON value serialises into memory");
        self.line.push(b'\n');
        if let Err(cause) = self.out.write_all(&self.line) {
            // Whatever part of the line got out is cut off (best effort: it fails only if the
            // file is gone), so the file stays whole lines for a reader or a resume.
            let _ = self.out.set_len(self.whole);
            return Err(OutputError::Write {
                path: self.path.clone(),
                cause,
            });
        }
        self.whole += self.line.len() as u64;
        Ok(())
    }
}

fn number(x: f64) -> Value {
    serde_json::Number::from_f64(x).map_or(Value::Null, Value::Number)
}

/// The file formats `--export-particles` can write.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum ExportFormat {
    /// `frame_00000.csv`: a header `x,y,vx,vy,density,pressure` (3D: `x,y,z,vx,vy,vz,…`), one
    /// row per particle.
    #[default]
    Csv,
    /// `frame_00000.vtk`: legacy VTK polydata (points, velocity, density, pressure) for ParaView.
    Vtk,
    /// Both files per frame.
    Both,
}

/// `DIR/frame_00000.csv` and/or `.vtk` per frame, each put in place by `atomic`.
pub struct ParticleExport {
    dir: PathBuf,
    format: ExportFormat,
}

impl ParticleExport {
    pub fn create(dir: &Path, format: ExportFormat) -> Result<ParticleExport, OutputError> {
        prepare_folder(dir)?;
        Ok(ParticleExport {
            dir: dir.to_path_buf(),
            format,
        })
    }

    /// Frame `frame`'s particles, at simulated time `time` (the VTK title shows it).
    pub fn write(&self, frame: u64, time: f64, fields: &ParticleFields) -> Result<(), OutputError> {
        if self.format != ExportFormat::Vtk {
            self.write_file(&format!("frame_{frame:05}.csv"), |w| write_csv(w, fields))?;
        }
        if self.format != ExportFormat::Csv {
            let title = format!("splash frame {frame}, t = {time} s");
            self.write_file(&format!("frame_{frame:05}.vtk"), |w| {
                write_vtk(w, &title, fields)
            })?;
        }
        Ok(())
    }

    fn write_file(
        &self,
        name: &str,
        body: impl FnOnce(&mut dyn Write) -> std::io::Result<()>,
    ) -> Result<(), OutputError> {
        let path = self.dir.join(name);
        atomic::write(&path, |w| {
            body(w).map_err(|cause| OutputError::Write {
                path: path.clone(),
                cause,
            })
        })?;
        Ok(())
    }
}

/// A header line, then per particle `x,y,vx,vy,density,pressure` (in 3D
/// `x,y,z,vx,vy,vz,density,pressure`); numbers in Rust's shortest round-trip form, so reading
/// them back gives the same f64s.
pub fn write_csv(w: &mut dyn Write, f: &ParticleFields) -> std::io::Result<()> {
    let d = f.dims();
    match d {
        3 => writeln!(w, "x,y,z,vx,vy,vz,density,pressure")?,
        _ => writeln!(w, "x,y,vx,vy,density,pressure")?,
    }
    for i in 0..f.len() {
        let (x, v) = (f.pos.get(i), f.vel.get(i));
        for c in x[..d].iter().chain(&v[..d]) {
            write!(w, "{c},")?;
        }
        writeln!(w, "{},{}", f.density[i], f.pressure[i])?;
    }
    Ok(())
}

/// Legacy VTK (version 3.0, ASCII) polydata: the particles as points (at z = 0 in 2D), one
/// vertex cell each (so ParaView draws them without a Glyph filter), velocity as a vector field
/// and density and pressure as scalar fields.
pub fn write_vtk(w: &mut dyn Write, title: &str, f: &ParticleFields) -> std::io::Result<()> {
    let n = f.len();
    // 2D files write the literal 0 they always have.
    let vector = |w: &mut dyn Write, v: [f64; 3]| match f.dims() {
        3 => writeln!(w, "{} {} {}", v[0], v[1], v[2]),
        _ => writeln!(w, "{} {} 0", v[0], v[1]),
    };
    // The title line must be one line of at most 256 characters.
    let title: String = title.replace(['\n', '\r'], " ").chars().take(255).collect();
    writeln!(
        w,
        "# vtk DataFile Version 3.0\n{title}\nASCII\nDATASET POLYDATA"
    )?;
    writeln!(w, "POINTS {n} double")?;
    for i in 0..n {
        vector(w, f.pos.get(i))?;
    }
    writeln!(w, "VERTICES {n} {}", 2 * n)?;
    for i in 0..n {
        writeln!(w, "1 {i}")?;
    }
    writeln!(w, "POINT_DATA {n}\nVECTORS velocity double")?;
    for i in 0..n {
        vector(w, f.vel.get(i))?;
    }
    for (name, values) in [("density", f.density), ("pressure", f.pressure)] {
        writeln!(w, "SCALARS {name} double 1\nLOOKUP_TABLE default")?;
        for x in values {
            writeln!(w, "{x}")?;
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::measure::Vectors;
    use glam::DVec2;

    fn fields() -> (Vec<DVec2>, Vec<DVec2>, Vec<f64>, Vec<f64>) {
        (
            vec![DVec2::new(0.1, 0.2), DVec2::new(0.30000000000000004, -1e-9)],
            vec![DVec2::new(1.5, -2.0), DVec2::ZERO],
            vec![1000.0, 1003.25],
            vec![0.0, 12.5],
        )
    }

    #[test]
    fn csv_round_trips_every_value() {
        let (pos, vel, density, pressure) = fields();
        let f = ParticleFields {
            pos: Vectors::D2(&pos),
            vel: Vectors::D2(&vel),
            density: &density,
            pressure: &pressure,
        };
        let mut out = Vec::new();
        write_csv(&mut out, &f).unwrap();
        let text = String::from_utf8(out).unwrap();
        let mut lines = text.lines();
        assert_eq!(lines.next(), Some("x,y,vx,vy,density,pressure"));
        for i in 0..2 {
            let row: Vec<f64> = lines
                .next()
                .unwrap()
                .split(',')
                .map(|x| x.parse().unwrap())
                .collect();
            assert_eq!(
                row,
                [
                    pos[i].x,
                    pos[i].y,
                    vel[i].x,
                    vel[i].y,
                    density[i],
                    pressure[i]
                ]
            );
        }
        assert_eq!(lines.next(), None);
    }

    /// A 3D scene's files carry z: a CSV column each for z and vz, VTK points and vectors with
    /// their own third component.
    #[test]
    fn a_3d_export_writes_z() {
        use glam::DVec3;
        let pos = [DVec3::new(0.1, 0.2, 0.3), DVec3::new(-1.0, 0.0, 2.5e-7)];
        let vel = [DVec3::new(1.0, -2.0, 0.5), DVec3::ZERO];
        let (density, pressure) = ([1000.0, 999.5], [3.0, 0.0]);
        let f = ParticleFields {
            pos: Vectors::D3(&pos),
            vel: Vectors::D3(&vel),
            density: &density,
            pressure: &pressure,
        };
        let mut csv = Vec::new();
        write_csv(&mut csv, &f).unwrap();
        let csv = String::from_utf8(csv).unwrap();
        let lines: Vec<&str> = csv.lines().collect();
        assert_eq!(
            lines,
            [
                "x,y,z,vx,vy,vz,density,pressure",
                "0.1,0.2,0.3,1,-2,0.5,1000,3",
                "-1,0,0.00000025,0,0,0,999.5,0"
            ]
        );
        let mut vtk = Vec::new();
        write_vtk(&mut vtk, "t", &f).unwrap();
        let vtk = String::from_utf8(vtk).unwrap();
        let lines: Vec<&str> = vtk.lines().collect();
        assert_eq!(
            lines[4..7],
            ["POINTS 2 double", "0.1 0.2 0.3", "-1 0 0.00000025"]
        );
        assert_eq!(
            lines[10..13],
            ["POINT_DATA 2", "VECTORS velocity double", "1 -2 0.5"]
        );
    }

    /// Reads the file back section by section, as VTK's legacy reader does.
    #[test]
    fn vtk_has_consistent_sections_and_the_values() {
        let (pos, vel, density, pressure) = fields();
        let f = ParticleFields {
            pos: Vectors::D2(&pos),
            vel: Vectors::D2(&vel),
            density: &density,
            pressure: &pressure,
        };
        let mut out = Vec::new();
        write_vtk(&mut out, "two\nparticles", &f).unwrap();
        let text = String::from_utf8(out).unwrap();
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(lines[0], "# vtk DataFile Version 3.0");
        assert_eq!(lines[1], "two particles");
        assert_eq!(
            lines[2..5],
            ["ASCII", "DATASET POLYDATA", "POINTS 2 double"]
        );
        let nums = |l: &str| -> Vec<f64> { l.split(' ').map(|x| x.parse().unwrap()).collect() };
        assert_eq!(nums(lines[5]), [0.1, 0.2, 0.0]);
        assert_eq!(nums(lines[6]), [0.30000000000000004, -1e-9, 0.0]);
        assert_eq!(lines[7..10], ["VERTICES 2 4", "1 0", "1 1"]);
        assert_eq!(lines[10..12], ["POINT_DATA 2", "VECTORS velocity double"]);
        assert_eq!(nums(lines[12]), [1.5, -2.0, 0.0]);
        assert_eq!(nums(lines[13]), [0.0, 0.0, 0.0]);
        assert_eq!(
            lines[14..16],
            ["SCALARS density double 1", "LOOKUP_TABLE default"]
        );
        assert_eq!(nums(lines[16])[0], 1000.0);
        assert_eq!(nums(lines[17])[0], 1003.25);
        assert_eq!(
            lines[18..20],
            ["SCALARS pressure double 1", "LOOKUP_TABLE default"]
        );
        assert_eq!(lines[20..], ["0", "12.5"]);
    }
}
