//! The animated GIF of `--animate`: every follower's spacing error along the platoon, frame by
//! frame, at instants spread evenly over the run. Sampling is a counter per step; drawing is
//! plotters' GIF backend, each frame drawn in few colours first so that it compresses well.

use std::path::Path;

use anyhow::anyhow;
use plotters::prelude::*;

use super::style::{self, err};
use super::trace::TraceRow;

/// The file written into the run's (or platoon's) folder.
pub const FILE: &str = "spacing_errors.gif";
/// Frames of a run of at least this many steps: 10 s of animation at `FRAME_DELAY_MS`.
pub const FRAMES: usize = 100;
/// How long each frame shows (10 fps; GIF delays are in units of 10 ms).
pub const FRAME_DELAY_MS: u32 = 100;
/// Pixel size of the GIF.
pub const SIZE: (u32, u32) = (640, 360);
/// Every colour channel is rounded to a multiple of this (3 levels): anti-aliased text in a
/// handful of shades instead of dozens keeps a frame near 4 KB instead of 8.
const CHANNEL_STEP: u32 = 128;
/// The y axis spans at least +-this, so that a quiet run does not fill it with noise.
pub const MIN_HALF_RANGE_M: f64 = 0.1;
/// Earlier frames drawn faintly behind each frame.
const TRAIL: usize = 4;

/// Every follower's spacing error at the frame instants: steps 0, ..., the last planned step,
/// evenly spread.
#[derive(Clone, Debug, PartialEq)]
pub struct Frames {
    followers: usize,
    last_step: u64,
    frames: usize,
    /// Steps recorded so far (the next one's index).
    seen: u64,
    next_due: u64,
    times_s: Vec<f64>,
    /// Frame-major: frame k's follower i at k * followers + i - 1; NaN where it had no error.
    errors_m: Vec<f64>,
}

impl Frames {
    /// Frames for `followers` followers over steps 0..=`last_step`: `FRAMES`, or one per step
    /// when there are fewer steps.
    pub fn new(followers: usize, last_step: u64) -> Self {
        let frames = (last_step.saturating_add(1)).min(FRAMES as u64) as usize;
        Self {
            followers,
            last_step,
            frames,
            seen: 0,
            next_due: 0,
            times_s: Vec::with_capacity(frames),
            errors_m: Vec::with_capacity(frames * followers),
        }
    }

    /// The step of frame `k`.
    fn due(&self, k: usize) -> u64 {
        if self.frames < 2 {
            return 0;
        }
        (k as u128 * self.last_step as u128 / (self.frames - 1) as u128) as u64
    }

    /// Takes one step's rows (leader first); keeps them when the step is a frame's.
    pub fn push(&mut self, rows: &[TraceRow]) {
        let step = self.seen;
        self.seen += 1;
        if step != self.next_due || self.times_s.len() == self.frames {
            return;
        }
        let Some(first) = rows.first() else {
            return;
        };
        self.times_s.push(first.time_s);
        let errors = (1..=self.followers).map(|i| {
            rows.get(i)
                .filter(|r| r.present && r.gap_m.is_some())
                .and_then(|r| r.spacing_error_m)
                .unwrap_or(f64::NAN)
        });
        self.errors_m.extend(errors);
        self.next_due = self.due(self.times_s.len());
    }

    /// The number of frames kept so far.
    pub fn len(&self) -> usize {
        self.times_s.len()
    }

    /// Whether no frame was kept.
    pub fn is_empty(&self) -> bool {
        self.times_s.is_empty()
    }

    /// Frame `k`'s errors, follower 1 first.
    fn errors(&self, k: usize) -> &[f64] {
        &self.errors_m[k * self.followers..(k + 1) * self.followers]
    }

    /// Half the y range: the largest |e| of the frames from `from_s` on (all frames when none
    /// is that late), padded, and at least `MIN_HALF_RANGE_M`. Earlier errors are clipped to it,
    /// so that a start-up transient does not flatten the rest of the run.
    pub fn half_range_m(&self, from_s: f64) -> f64 {
        let late = self.times_s.iter().position(|&t| t >= from_s).unwrap_or(0);
        let peak = self.errors_m[late * self.followers..]
            .iter()
            .filter(|e| e.is_finite())
            .fold(0.0, |m: f64, e| m.max(e.abs()));
        (1.1 * peak).max(MIN_HALF_RANGE_M)
    }
}

/// A frame's errors as (follower, e) points; a follower without an error is left out.
fn points(errors: &[f64], half: f64) -> Vec<(f64, f64)> {
    errors
        .iter()
        .enumerate()
        .filter(|(_, e)| e.is_finite())
        .map(|(i, &e)| ((i + 1) as f64, e.clamp(-half, half)))
        .collect()
}

/// Draws `frames` into the GIF at `path` (whole or not at all); `title` heads every frame, with
/// its time. The y range fits the errors from `scale_from_s` on (the objectives' transient).
pub fn write(frames: &Frames, path: &Path, title: &str, scale_from_s: f64) -> anyhow::Result<()> {
    let fail = |e: &dyn std::fmt::Display| anyhow!("writing {}: {e}", path.display());
    if frames.is_empty() {
        return Err(fail(&"the run recorded no step"));
    }
    let part = path.with_extension("gif.part");
    // Created here first for a plain I/O error (plotters' own says IOError(Os { .. })).
    let drawn = std::fs::File::create(&part)
        .map_err(|e| fail(&e))
        .and_then(|_| draw(frames, &part, title, scale_from_s).map_err(|e| fail(&e)))
        .and_then(|()| std::fs::rename(&part, path).map_err(|e| fail(&e)));
    if drawn.is_err() {
        let _ = std::fs::remove_file(&part);
    }
    drawn
}

/// Every frame into the GIF at `path`.
fn draw(frames: &Frames, path: &Path, title: &str, scale_from_s: f64) -> anyhow::Result<()> {
    let backend = BitMapBackend::gif(path, SIZE, FRAME_DELAY_MS).map_err(err)?;
    let gif = backend.into_drawing_area();
    let n = frames.followers;
    let half = frames.half_range_m(scale_from_s);
    let mut rgb = vec![0u8; 3 * (SIZE.0 * SIZE.1) as usize];
    for k in 0..frames.len() {
        {
            let root = BitMapBackend::with_buffer(&mut rgb, SIZE).into_drawing_area();
            draw_frame(&root, frames, k, n, half, title)?;
            root.present().map_err(err)?;
        }
        posterize(&mut rgb);
        let image = BitMapElement::with_ref((0, 0), SIZE, &rgb).expect("a frame-sized buffer");
        gif.draw(&image).map_err(err)?;
        gif.present().map_err(err)?;
    }
    Ok(())
}

/// Rounds every channel to a multiple of `CHANNEL_STEP` (255 stays 255).
fn posterize(rgb: &mut [u8]) {
    for c in rgb {
        let level = (u32::from(*c) + CHANNEL_STEP / 2) / CHANNEL_STEP;
        *c = (level * CHANNEL_STEP).min(255) as u8;
    }
}

/// Frame `k`: its bars and line over the faint lines of the `TRAIL` frames before it.
fn draw_frame(
    root: &style::Area,
    frames: &Frames,
    k: usize,
    n: usize,
    half: f64,
    title: &str,
) -> anyhow::Result<()> {
    root.fill(&WHITE).map_err(err)?;
    let clipped = frames.errors(k).iter().any(|e| e.abs() > half);
    let caption = format!(
        "{title}   t = {:.2} s{}",
        frames.times_s[k],
        if clipped { "   (clipped)" } else { "" }
    );
    let mut chart = ChartBuilder::on(root)
        .caption(caption, (style::FONT, 20))
        .margin(12)
        .x_label_area_size(style::X_LABEL_AREA)
        .y_label_area_size(70)
        .build_cartesian_2d(0.5..n as f64 + 0.5, -half..half)
        .map_err(err)?;
    chart
        .configure_mesh()
        .disable_x_mesh()
        // Few flat colours keep every frame small.
        .max_light_lines(0)
        .x_labels(n.clamp(1, 20))
        .y_labels(7)
        .x_label_formatter(&|x| format!("{x:.0}"))
        .x_desc("follower")
        .y_desc("spacing error e_i (m)")
        .draw()
        .map_err(err)?;
    chart
        .draw_series(LineSeries::new([(0.5, 0.0), (n as f64 + 0.5, 0.0)], BLACK))
        .map_err(err)?;
    let now = points(frames.errors(k), half);
    let bar = BLUE.mix(0.25).filled();
    chart
        .draw_series(
            now.iter()
                .map(|&(x, e)| Rectangle::new([(x - 0.3, 0.0), (x + 0.3, e)], bar)),
        )
        .map_err(err)?;
    for back in (1..=TRAIL.min(k)).rev() {
        let faint = BLACK.mix(0.35 - 0.05 * back as f64);
        chart
            .draw_series(LineSeries::new(
                points(frames.errors(k - back), half),
                faint,
            ))
            .map_err(err)?;
    }
    let line = RED.stroke_width(style::LINE_WIDTH);
    chart
        .draw_series(LineSeries::new(now.iter().copied(), line))
        .map_err(err)?;
    chart
        .draw_series(now.iter().map(|&p| Circle::new(p, 4, RED.filled())))
        .map_err(err)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Leader and `n` followers at `step`, follower i's error i * step.
    fn rows(n: usize, step: u64) -> Vec<TraceRow> {
        (0..=n)
            .map(|v| TraceRow {
                step,
                time_s: step as f64 * 0.01,
                vehicle: v as u32,
                present: true,
                gap_m: (v > 0).then_some(4.0),
                spacing_error_m: (v > 0).then_some(v as f64 * step as f64),
                ..TraceRow::BLANK
            })
            .collect()
    }

    #[test]
    fn frames_are_spread_evenly_from_the_first_step_to_the_last() {
        let last = 10_000;
        let mut f = Frames::new(2, last);
        for k in 0..=last {
            f.push(&rows(2, k));
        }
        assert_eq!(f.len(), FRAMES);
        assert_eq!(f.times_s[0], 0.0);
        assert_eq!(f.times_s[FRAMES - 1], last as f64 * 0.01);
        let gaps: Vec<f64> = f.times_s.windows(2).map(|w| w[1] - w[0]).collect();
        let (lo, hi) = gaps
            .iter()
            .fold((f64::MAX, 0.0f64), |(l, h), g| (l.min(*g), h.max(*g)));
        assert!(hi - lo <= 0.01 + 1e-9, "gaps {lo}..{hi}");
        assert_eq!(f.errors(FRAMES - 1), &[10_000.0, 20_000.0]);
    }

    #[test]
    fn posterizing_keeps_black_white_and_pure_colours() {
        let mut px = [0, 255, 191, 20, 40, 100];
        posterize(&mut px);
        assert_eq!(px, [0, 255, 128, 0, 0, 128]);
    }

    #[test]
    fn a_run_shorter_than_the_frames_keeps_every_step() {
        let mut f = Frames::new(3, 9);
        for k in 0..=9 {
            f.push(&rows(3, k));
        }
        assert_eq!(f.len(), 10);
    }

    #[test]
    fn a_quiet_run_still_gets_the_minimum_range_and_an_absent_follower_is_not_drawn() {
        let mut f = Frames::new(2, 0);
        let mut r = rows(2, 0);
        r[2].present = false;
        f.push(&r);
        assert_eq!(f.half_range_m(0.0), MIN_HALF_RANGE_M);
        assert!(f.errors(0)[1].is_nan());
        assert_eq!(points(f.errors(0), 1.0), vec![(1.0, 0.0)]);
    }
}
