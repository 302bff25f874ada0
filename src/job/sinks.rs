//! The one place that builds a job's frame sinks: the PNG sequence, and the video, animated PNG
//! and contact sheet the request asks for, behind one tee.

use super::plan::Job;
use crate::output::apng::Apng;
use crate::output::png::PngSequence;
use crate::output::sheet::{self, ContactSheet};
use crate::output::video::{self, Video};
use crate::output::{FrameSink, OutputError, Tee};

/// The PNG sequence first: its folder is checked (and created) before anything else is opened.
pub fn png(job: &Job, workers: usize) -> Result<PngSequence, OutputError> {
    let o = &job.scene.output;
    let frame_bytes = o.width as usize * o.height as usize * 4;
    PngSequence::new(&job.out, workers, frame_bytes)
}

/// The tee of `frames` and the other sinks `job` asks for. The animations announce their frame
/// count up front: the frames this run writes.
pub fn tee(job: &Job, frames: PngSequence, sheet_frames: u64) -> Result<Tee<'static>, OutputError> {
    let o = &job.scene.output;
    let written = job.selection.frames();
    // Opened in this order, so the first bad path fails as it always has.
    let sheet = job
        .files
        .contact_sheet
        .as_deref()
        .map(|p| ContactSheet::new(p, sheet::pick(&written, sheet_frames as usize)))
        .transpose()?;
    let apng = job
        .files
        .apng
        .as_deref()
        .map(|p| Apng::create(p, o.width, o.height, written.len() as u32, o.fps))
        .transpose()?;
    let video = job
        .files
        .video
        .as_deref()
        .map(|p| Video::create(&video::ffmpeg_program(), p, o.width, o.height, o.fps))
        .transpose()?;
    let mut sinks: Vec<Box<dyn FrameSink>> = vec![Box::new(frames)];
    sinks.extend(video.map(|v| Box::new(v) as Box<dyn FrameSink>));
    sinks.extend(apng.map(|a| Box::new(a) as Box<dyn FrameSink>));
    sinks.extend(sheet.map(|s| Box::new(s) as Box<dyn FrameSink>));
    Ok(Tee { sinks })
}
