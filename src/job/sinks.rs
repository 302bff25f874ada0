//! The one place that builds a job's frame sinks: the PNG sequence, and the video, animated PNG
//! and contact sheet the request asks for, behind one tee.

use super::files::Files;
use super::plan::Job;
use crate::output::apng::Apng;
use crate::output::png::{Compression, PngSequence};
use crate::output::sheet::{self, ContactSheet};
use crate::output::video::{self, Video};
use crate::output::{FrameSink, OutputError, Tee};
use crate::scene::PngCompression;

/// The scene's `output.png_compression` as the encoders take it (`output` knows no scene).
pub fn level(c: PngCompression) -> Compression {
    match c {
        PngCompression::Fast => Compression::Fast,
        PngCompression::Default => Compression::Default,
        PngCompression::Best => Compression::Best,
    }
}

/// The PNG sequence first: its folder is checked (and created) before anything else is opened.
pub fn png(job: &Job, workers: usize) -> Result<PngSequence, OutputError> {
    let o = &job.scene.output;
    let frame_bytes = o.width as usize * o.height as usize * 4;
    PngSequence::with_level(&job.out, workers, frame_bytes, level(o.png_compression))
}

/// The tee of `frames` and the other sinks `job` asks for. The animations announce their frame
/// count up front: the frames this run writes.
pub fn tee(job: &Job, frames: PngSequence, sheet_frames: u64) -> Result<Tee<'static>, OutputError> {
    let o = &job.scene.output;
    let whole = WholeFiles {
        files: &job.files,
        width: o.width,
        height: o.height,
        fps: o.fps,
        sheet_frames,
        level: level(o.png_compression),
    };
    let mut sinks: Vec<Box<dyn FrameSink>> = vec![Box::new(frames)];
    sinks.extend(whole.open(&job.selection.frames())?);
    Ok(Tee { sinks })
}

/// The files made of all of a render's frames: a video, an animated PNG, a contact sheet.
pub struct WholeFiles<'a> {
    pub files: &'a Files,
    pub width: u32,
    pub height: u32,
    pub fps: f64,
    pub sheet_frames: u64,
    /// The level of the animation and the contact sheet.
    pub level: Compression,
}

impl WholeFiles<'_> {
    /// The sinks of the files asked for, to be handed the frames `written`, in order.
    pub fn open(&self, written: &[u64]) -> Result<Vec<Box<dyn FrameSink>>, OutputError> {
        let (w, h, fps) = (self.width, self.height, self.fps);
        // Opened in this order, so the first bad path fails as it always has.
        let sheet = self
            .files
            .contact_sheet
            .as_deref()
            .map(|p| {
                let chosen = sheet::pick(written, self.sheet_frames as usize);
                ContactSheet::with_level(p, chosen, self.level)
            })
            .transpose()?;
        let apng = self
            .files
            .apng
            .as_deref()
            .map(|p| Apng::create(p, w, h, written.len() as u32, fps, self.level))
            .transpose()?;
        let video = self
            .files
            .video
            .as_deref()
            .map(|p| {
                let program = video::ffmpeg_program().map_err(|e| OutputError::Video {
                    path: p.to_path_buf(),
                    message: e.to_string(),
                })?;
                Video::create(&program, p, w, h, fps)
            })
            .transpose()?;
        let mut sinks: Vec<Box<dyn FrameSink>> = Vec::new();
        sinks.extend(video.map(|v| Box::new(v) as Box<dyn FrameSink>));
        sinks.extend(apng.map(|a| Box::new(a) as Box<dyn FrameSink>));
        sinks.extend(sheet.map(|s| Box::new(s) as Box<dyn FrameSink>));
        Ok(sinks)
    }
}
