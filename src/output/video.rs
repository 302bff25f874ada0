//! `--video FILE.mp4`: frames piped to ffmpeg as raw RGBA and encoded as H.264 yuv420p.
//!
//! ffmpeg is checked (present, with libx264) before any simulation work. It runs in its own
//! process group, so a Ctrl-C in the terminal reaches splash only: splash stops after the frame
//! in flight and closes the pipe, and ffmpeg finishes a playable file. ffmpeg writes the video
//! under a temporary name (an `atomic::Pending`) that is put in place when it has finished, so
//! the final name never holds a truncated file. A writer thread feeds the pipe, so encoding
//! overlaps with rendering.

use std::io::{Read, Write};
use std::os::unix::process::CommandExt;
use std::path::{Path, PathBuf};
use std::process::{Child, ChildStdin, Command, Stdio};
use std::sync::mpsc::{self, Receiver, SyncSender};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use super::atomic::Pending;
use super::{Frame, FrameSink, OutputError, SinkStats};

/// The environment variable naming the ffmpeg executable (default: `ffmpeg` on the PATH).
pub const FFMPEG_ENV: &str = "SPLASH_FFMPEG";

#[derive(Debug, thiserror::Error)]
pub enum VideoError {
    #[error(
        "--video needs ffmpeg, and `{program}` could not be run ({cause}); install it (Debian/Ubuntu: `apt-get install ffmpeg`) or point ${FFMPEG_ENV} at it, or use --apng for a pure-Rust animation"
    )]
    Missing {
        program: String,
        cause: std::io::Error,
    },
    #[error(
        "--video needs ffmpeg's libx264 encoder, which `{program}` lacks; install a full build (Debian/Ubuntu: `apt-get install ffmpeg`) or use --apng"
    )]
    NoX264 { program: String },
    #[error("--video {path}: the file name must end in .mp4 (the container is MP4, H.264)")]
    Extension { path: PathBuf },
    #[error(
        "${FFMPEG_ENV} is not valid UTF-8 ({0}); set it to the path of ffmpeg in UTF-8, or unset it to run `ffmpeg` from the PATH"
    )]
    NotUnicode(String),
}

/// The ffmpeg to run: `$SPLASH_FFMPEG` or `ffmpeg`; a value that is not UTF-8 is refused, not
/// passed over for the one on the PATH.
pub fn ffmpeg_program() -> Result<String, VideoError> {
    match std::env::var(FFMPEG_ENV) {
        Ok(v) => Ok(v),
        Err(std::env::VarError::NotPresent) => Ok("ffmpeg".into()),
        Err(std::env::VarError::NotUnicode(v)) => Err(VideoError::NotUnicode(format!("{v:?}"))),
    }
}

/// Check that ffmpeg runs and has libx264: the check `--video` makes before any work.
pub fn check_ffmpeg(program: &str) -> Result<(), VideoError> {
    let out = Command::new(program)
        .args(["-hide_banner", "-loglevel", "error", "-encoders"])
        .stdin(Stdio::null())
        .stderr(Stdio::null())
        .output()
        .map_err(|cause| VideoError::Missing {
            program: program.into(),
            cause,
        })?;
    let listed = String::from_utf8_lossy(&out.stdout);
    if !out.status.success() || !listed.lines().any(|l| l.contains(" libx264 ")) {
        return Err(VideoError::NoX264 {
            program: program.into(),
        });
    }
    Ok(())
}

/// The ffmpeg arguments for `width × height` RGBA frames (top row first) at `fps` into `out`.
/// H.264 4:2:0 needs even sizes: odd ones are padded by one black row or column.
pub fn ffmpeg_args(width: u32, height: u32, fps: f64, out: &Path) -> Vec<String> {
    let mut args: Vec<String> = [
        "-y",
        "-hide_banner",
        "-loglevel",
        "error",
        "-nostdin",
        "-f",
        "rawvideo",
        "-pix_fmt",
        "rgba",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    args.extend(["-s".into(), format!("{width}x{height}")]);
    args.extend(["-r".into(), format!("{fps}")]);
    args.extend(["-i".into(), "pipe:0".into()]);
    if width % 2 == 1 || height % 2 == 1 {
        args.extend(["-vf".into(), "pad=ceil(iw/2)*2:ceil(ih/2)*2".into()]);
    }
    for a in [
        "-c:v",
        "libx264",
        "-pix_fmt",
        "yuv420p",
        "-crf",
        "20",
        "-preset",
        "veryfast",
        "-movflags",
        "+faststart",
        "-f",
        "mp4",
    ] {
        args.push(a.into());
    }
    args.push(out.display().to_string());
    args
}

pub struct Video {
    path: PathBuf,
    /// `None` once the video is in place or discarded.
    tmp: Option<Pending>,
    child: Option<Child>,
    queue: Option<SyncSender<Frame>>,
    writer: Option<JoinHandle<Result<Duration, std::io::Error>>>,
    buffers: Receiver<Vec<u8>>,
    stderr: Option<JoinHandle<String>>,
    frame_bytes: usize,
    stats: SinkStats,
}

impl Video {
    /// Start ffmpeg writing `path` (which must end in .mp4) from frames of `width × height`.
    pub fn create(
        program: &str,
        path: &Path,
        width: u32,
        height: u32,
        fps: f64,
    ) -> Result<Video, OutputError> {
        // Created now, so an unusable folder fails here, not when the first frame arrives; per
        // process, since an ffmpeg orphaned by a killed run may still be writing its own.
        let tmp = Pending::create_per_process(path)?;
        let mut child = Command::new(program)
            .args(ffmpeg_args(width, height, fps, tmp.path()))
            .stdin(Stdio::piped())
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .process_group(0)
            .spawn()
            .map_err(|cause| OutputError::Write {
                path: program.into(),
                cause,
            })?;
        let stdin = child.stdin.take().expect("piped stdin");
        let mut err_pipe = child.stderr.take().expect("piped stderr");
        let stderr = std::thread::Builder::new()
            .name("ffmpeg-stderr".into())
            .spawn(move || {
                let mut s = String::new();
                let _ = err_pipe.read_to_string(&mut s);
                s
            })
            .expect("spawning the ffmpeg stderr reader");
        let (queue, jobs) = mpsc::sync_channel::<Frame>(2);
        let (buffer_tx, buffers) = mpsc::channel();
        let writer = std::thread::Builder::new()
            .name("ffmpeg-pipe".into())
            .spawn(move || feed(stdin, jobs, buffer_tx))
            .expect("spawning the ffmpeg writer");
        Ok(Video {
            path: path.to_path_buf(),
            tmp: Some(tmp),
            child: Some(child),
            queue: Some(queue),
            writer: Some(writer),
            buffers,
            stderr: Some(stderr),
            frame_bytes: width as usize * height as usize * 4,
            stats: SinkStats {
                workers: 1,
                ..Default::default()
            },
        })
    }

    /// Close the pipe, wait for ffmpeg, and report why it failed if it did.
    fn close(&mut self) -> Result<(), OutputError> {
        self.queue = None;
        let fed = self.writer.take().map(|w| w.join());
        let status = self.child.take().map(|mut c| c.wait());
        let log = self
            .stderr
            .take()
            .and_then(|h| h.join().ok())
            .unwrap_or_default();
        let fail = |message: String| OutputError::Video {
            path: self.path.clone(),
            message,
        };
        // One line, as every error: ffmpeg's lines joined.
        let log = log
            .lines()
            .map(str::trim)
            .filter(|l| !l.is_empty())
            .collect::<Vec<_>>()
            .join("; ");
        let log = log.as_str();
        match status {
            // ffmpeg runs at `-loglevel error`, so anything it says is an error; some (a
            // trailer that did not fit on a full disk) it reports and still exits 0, leaving a
            // file no player opens.
            Some(Ok(s)) if s.success() && !log.is_empty() => {
                return Err(fail(format!("ffmpeg reported an error: {log}")));
            }
            Some(Ok(s)) if s.success() => {}
            Some(Ok(s)) => return Err(fail(format!("ffmpeg exited with {s}: {log}"))),
            Some(Err(e)) => return Err(fail(format!("waiting for ffmpeg: {e}"))),
            None => {}
        }
        match fed {
            Some(Ok(Ok(t))) => self.stats.encode += t,
            Some(Ok(Err(e))) => return Err(fail(format!("writing frames to ffmpeg: {e}; {log}"))),
            Some(Err(_)) => return Err(OutputError::PoolGone),
            None => {}
        }
        Ok(())
    }
}

/// The writer thread: frames from the queue into ffmpeg's stdin; the pipe closes when the queue
/// does. Returns the time spent writing (ffmpeg's back-pressure, i.e. its encoding time).
fn feed(
    mut stdin: ChildStdin,
    jobs: Receiver<Frame>,
    buffers: mpsc::Sender<Vec<u8>>,
) -> Result<Duration, std::io::Error> {
    let mut busy = Duration::ZERO;
    for frame in jobs {
        let t0 = Instant::now();
        stdin.write_all(&frame.rgba)?;
        busy += t0.elapsed();
        let _ = buffers.send(frame.rgba);
    }
    stdin.flush()?;
    Ok(busy)
}

impl FrameSink for Video {
    fn buffer(&mut self) -> Vec<u8> {
        self.buffers.try_recv().unwrap_or_default()
    }

    fn write(&mut self, frame: Frame) -> Result<(), OutputError> {
        debug_assert_eq!(frame.rgba.len(), self.frame_bytes);
        let sent = self.queue.as_ref().map(|q| q.send(frame));
        if !matches!(sent, Some(Ok(()))) {
            // The writer stopped: ffmpeg died or the pipe broke; `close` says why.
            let closed = self.close();
            self.tmp = None;
            closed?;
            return Err(OutputError::Video {
                path: self.path.clone(),
                message: "ffmpeg stopped reading frames".into(),
            });
        }
        self.stats.frames += 1;
        self.stats.bytes += self.frame_bytes as u64;
        Ok(())
    }

    fn finish(&mut self) -> Result<SinkStats, OutputError> {
        let closed = self.close();
        let tmp = self.tmp.take();
        closed?;
        if self.stats.frames > 0
            && let Some(tmp) = tmp
        {
            self.stats.bytes = tmp.commit()?;
        }
        Ok(self.stats)
    }
}

impl Drop for Video {
    /// A run that failed elsewhere: stop ffmpeg, then (as `tmp` drops) leave no partial file.
    fn drop(&mut self) {
        if self.child.is_some() {
            self.queue = None;
            if let Some(w) = self.writer.take() {
                let _ = w.join();
            }
            if let Some(mut c) = self.child.take() {
                let _ = c.wait();
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn odd_sizes_are_padded_and_even_ones_not() {
        let odd = ffmpeg_args(321, 240, 50.0, Path::new("a.mp4"));
        assert!(odd.iter().any(|a| a.starts_with("pad=")), "{odd:?}");
        let even = ffmpeg_args(320, 240, 29.97, Path::new("a.mp4"));
        assert!(!even.iter().any(|a| a.starts_with("pad=")), "{even:?}");
        assert!(even.windows(2).any(|w| w == ["-r", "29.97"]), "{even:?}");
        assert!(even.windows(2).any(|w| w == ["-s", "320x240"]), "{even:?}");
        assert_eq!(even.last().unwrap(), "a.mp4");
    }

    /// An ffmpeg that writes its file, says an error and exits 0 (a full disk at the trailer):
    /// the render fails naming it, and nothing is left under the video's name.
    #[test]
    fn an_error_ffmpeg_reports_fails_the_video_even_with_exit_status_0() {
        use std::os::unix::fs::PermissionsExt;
        let dir = tempfile::tempdir().unwrap();
        let fake = dir.path().join("ffmpeg");
        std::fs::write(
            &fake,
            "#!/bin/sh\nfor a; do out=$a; done\ncat > \"$out\"\necho 'Error writing trailer of x: No space left on device' >&2\n",
        )
        .unwrap();
        std::fs::set_permissions(&fake, std::fs::Permissions::from_mode(0o755)).unwrap();
        let path = dir.path().join("v.mp4");
        let mut v = Video::create(fake.to_str().unwrap(), &path, 4, 4, 25.0).unwrap();
        for index in 0..3 {
            let rgba = vec![0u8; 64];
            v.write(Frame {
                index,
                time: 0.0,
                width: 4,
                height: 4,
                rgba,
            })
            .unwrap();
        }
        let e = v.finish().unwrap_err().to_string();
        assert!(e.contains("No space left on device"), "{e}");
        assert!(!path.exists(), "a failed video was put in place");
    }

    #[test]
    fn a_missing_ffmpeg_is_named_with_the_install_command() {
        let e = check_ffmpeg("/nonexistent/ffmpeg").unwrap_err();
        let s = e.to_string();
        assert!(s.contains("apt-get install ffmpeg"), "{s}");
        assert!(s.contains(FFMPEG_ENV), "{s}");
    }
}
