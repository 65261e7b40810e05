//! The editor's frame times: the last few seconds of frames, shown in the status bar and,
//! with `optiworld view --frame-stats`, printed every few seconds (software rasterisers
//! such as lavapipe draw a large point map at a few frames a second; this says how many).

use std::collections::VecDeque;
use std::time::Duration;

use bevy::prelude::*;

/// How many frames the statistics cover.
const WINDOW: usize = 240;

/// The durations of the last [`WINDOW`] frames (wall clock, between frame starts).
#[derive(Resource, Default)]
pub struct FrameTimes {
    frames: VecDeque<Duration>,
    /// Frames since the last printed report.
    since_report: usize,
    /// Time since the last printed report.
    report_clock: Duration,
}

impl FrameTimes {
    /// Adds one frame's duration, dropping the oldest beyond the window.
    pub fn record(&mut self, frame: Duration) {
        if self.frames.len() == WINDOW {
            self.frames.pop_front();
        }
        self.frames.push_back(frame);
        self.since_report += 1;
        self.report_clock += frame;
    }

    /// Median and 95th percentile frame time in milliseconds (None before any frame).
    pub fn median_p95_ms(&self) -> Option<(f32, f32)> {
        let mut ms: Vec<f32> = self.frames.iter().map(|d| d.as_secs_f32() * 1e3).collect();
        if ms.is_empty() {
            return None;
        }
        ms.sort_by(f32::total_cmp);
        let at = |q: f32| ms[((ms.len() - 1) as f32 * q).round() as usize];
        Some((at(0.5), at(0.95)))
    }

    /// The status bar's text: "frame 45 ms (p95 60)".
    pub fn status_text(&self) -> Option<String> {
        self.median_p95_ms()
            .map(|(median, p95)| format!("frame {median:.0} ms (p95 {p95:.0})"))
    }
}

/// Every frame: the real time since the previous one.
pub fn record_frame_time(time: Res<Time<Real>>, mut frames: ResMut<FrameTimes>) {
    let dt = time.delta();
    if dt > Duration::ZERO {
        frames.record(dt);
    }
}

/// With `--frame-stats`: how often the statistics are printed.
#[derive(Resource, Clone, Copy)]
pub struct FrameStatsReport {
    pub every: Duration,
}

/// Prints the statistics of the window to stderr every [`FrameStatsReport::every`].
pub fn report_frame_times(
    report: Res<FrameStatsReport>,
    mut frames: ResMut<FrameTimes>,
    cloud: Query<&Mesh3d, With<super::cloud::PointCloud>>,
    meshes: Res<Assets<Mesh>>,
) {
    if frames.report_clock < report.every {
        return;
    }
    let triangles = cloud
        .iter()
        .filter_map(|m| meshes.get(&m.0))
        .map(|m| m.indices().map_or(0, |i| i.len() / 3))
        .sum::<usize>();
    if let Some((median, p95)) = frames.median_p95_ms() {
        eprintln!(
            "frame time: median {median:.1} ms, p95 {p95:.1} ms over the last {} frames \
             ({} in the last {:.1} s); point cloud {triangles} triangles",
            frames.frames.len(),
            frames.since_report,
            frames.report_clock.as_secs_f32(),
        );
    }
    frames.since_report = 0;
    frames.report_clock = Duration::ZERO;
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn statistics_cover_the_last_window_of_frames() {
        let mut f = FrameTimes::default();
        assert_eq!(f.median_p95_ms(), None);
        // Old slow frames leave the window.
        for _ in 0..WINDOW {
            f.record(Duration::from_millis(500));
        }
        for i in 0..WINDOW {
            f.record(Duration::from_millis(if i % 10 == 0 { 100 } else { 10 }));
        }
        let (median, p95) = f.median_p95_ms().expect("frames");
        assert_eq!(median, 10.0);
        assert_eq!(p95, 100.0);
        assert_eq!(f.status_text().as_deref(), Some("frame 10 ms (p95 100)"));
    }
}
