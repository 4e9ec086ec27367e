//! The timeline as a static SVG (`fgc compile --emit svg`), for docs: one lane per queue, time
//! left to right as [`simulate`] replays the schedule, every submission a block coloured by its
//! frame (so frame N's async tail is seen beside frame N+1's graphics work), a notch at a block's
//! start where barriers precede it, and each cross-queue wait an arrow from the signalling
//! block's end to the waiting block's start. Each block is a `<g class="block">` whose `<title>`
//! starts with its pass's name, so readers (and tests) find every scheduled pass.

use std::fmt::Write;

use crate::desc::Queue;
use crate::graph::{Graph, queue_index, queue_name};
use crate::schedule::Schedule;
use crate::simulate::{Timeline, simulate};

const LEFT: f64 = 92.0;
const TOP: f64 = 34.0;
const LANE: f64 = 46.0;
const BLOCK: f64 = 34.0;
const RIGHT: f64 = 16.0;
/// Width of the narrowest unit-cost block, and the widest the whole timeline may grow to.
const UNIT_PX: f64 = 48.0;
const MAX_WIDTH: f64 = 12_000.0;

/// One fill per frame, cycled; graphics and compute blocks of a frame share it.
pub const FRAME_COLOURS: [&str; 4] = ["#7aa6e0", "#e6a15c", "#7cc48a", "#c58bd6"];

/// Every submission costs one unit: how the timeline looks without measured times.
pub fn unit_costs(schedule: &Schedule) -> Vec<f64> {
    vec![1.0; schedule.submissions.len()]
}

/// The queues that have submissions, in the contract's order (graphics, then compute).
pub fn lanes(schedule: &Schedule) -> Vec<Queue> {
    [Queue::Graphics, Queue::AsyncCompute]
        .into_iter()
        .filter(|q| schedule.submissions.iter().any(|s| s.queue == *q))
        .collect()
}

/// The SVG of `schedule`'s timeline with `measured[s]` as submission s's GPU time in ms, or
/// one unit each (see [`unit_costs`]) without measurements.
pub fn to_svg(graph: &Graph, schedule: &Schedule, measured: Option<&[f64]>) -> String {
    let units = unit_costs(schedule);
    let gpu_ms = measured.unwrap_or(&units);
    let timeline = simulate(graph, schedule, gpu_ms);
    let lanes = lanes(schedule);
    let lane_of = |q: Queue| lanes.iter().position(|l| *l == q).unwrap_or(0);
    let scale = px_per_unit(&timeline, gpu_ms);
    let width = LEFT + timeline.makespan_ms * scale + RIGHT;
    let height = TOP + LANE * lanes.len() as f64 + 40.0;
    let x = |t: f64| LEFT + t * scale;
    let lane_y = |lane: usize| TOP + LANE * lane as f64 + (LANE - BLOCK) / 2.0;

    let mut out = String::new();
    let _ = writeln!(
        out,
        r##"<svg xmlns="http://www.w3.org/2000/svg" width="{width:.0}" height="{height:.0}" viewBox="0 0 {width:.0} {height:.0}" font-family="Helvetica, Arial, sans-serif" font-size="11">"##
    );
    out.push_str(concat!(
        r##"<defs><marker id="arrow" viewBox="0 0 8 8" refX="7" refY="4" markerWidth="7" markerHeight="7" orient="auto-start-reverse">"##,
        r##"<path d="M0,0 L8,4 L0,8 z" fill="#444"/></marker></defs>"##,
        "\n"
    ));
    let _ = writeln!(
        out,
        r##"<rect width="100%" height="100%" fill="#ffffff"/><text x="8" y="18" font-size="13" font-weight="bold">{} — {} submissions over {} frame(s), {}</text>"##,
        escape(&graph.name),
        schedule.submissions.len(),
        schedule.frames,
        match measured {
            None => "one unit per submission".to_string(),
            Some(_) => format!("{:.3} ms makespan", timeline.makespan_ms),
        }
    );
    for (lane, queue) in lanes.iter().enumerate() {
        let y = TOP + LANE * lane as f64;
        let _ = writeln!(
            out,
            r##"<rect x="0" y="{y:.1}" width="{width:.0}" height="{LANE}" fill="{}"/><text x="8" y="{:.1}">{}</text>"##,
            if lane % 2 == 0 { "#f4f6fa" } else { "#fbf7f1" },
            y + LANE / 2.0 + 4.0,
            queue_name(*queue)
        );
    }
    for span in &timeline.spans {
        let s = span.submission;
        let sub = &schedule.submissions[s];
        let pass = graph.pass(sub.pass);
        let (x0, w) = (x(span.start_ms), (span.end_ms - span.start_ms) * scale);
        let y = lane_y(lane_of(sub.queue));
        let barriers = schedule.barriers.of(s).len();
        let _ = write!(
            out,
            r##"<g class="block" data-submission="{s}"><title>{} ({}, frame {}, {}, #{s}, {} barrier(s), {:.3} to {:.3})</title><rect x="{x0:.2}" y="{y:.1}" width="{:.2}" height="{BLOCK}" rx="3" fill="{}" stroke="#333" stroke-width="0.6"/>"##,
            escape(&pass.name),
            escape(&pass.kind),
            sub.frame,
            queue_name(sub.queue),
            barriers,
            span.start_ms,
            span.end_ms,
            w.max(0.5),
            FRAME_COLOURS[sub.frame as usize % FRAME_COLOURS.len()],
        );
        if barriers > 0 {
            let _ = write!(
                out,
                r##"<rect x="{x0:.2}" y="{y:.1}" width="{:.2}" height="{BLOCK}" fill="#333"/>"##,
                w.clamp(0.5, 3.0)
            );
        }
        let label = fit_label(&pass.name, w - 8.0);
        if !label.is_empty() {
            let _ = write!(
                out,
                r##"<text x="{:.2}" y="{:.1}">{}</text><text x="{:.2}" y="{:.1}" font-size="9" fill="#333">f{}</text>"##,
                x0 + 5.0,
                y + 14.0,
                escape(&label),
                x0 + 5.0,
                y + 27.0,
                sub.frame
            );
        }
        out.push_str("</g>\n");
    }
    // Cross-queue waits: the n-th signal of a queue is its n-th signalling submission.
    let mut signallers: [Vec<usize>; 2] = [Vec::new(), Vec::new()];
    for (s, sub) in schedule.submissions.iter().enumerate() {
        if sub.signal.is_some() {
            signallers[queue_index(sub.queue)].push(s);
        }
    }
    for (s, sub) in schedule.submissions.iter().enumerate() {
        for w in &sub.waits {
            let Some(&from) = signallers[queue_index(w.queue)].get(w.signal as usize - 1) else {
                continue;
            };
            let (a, b) = (&timeline.spans[from], &timeline.spans[s]);
            let (ya, yb) = (lane_y(lane_of(w.queue)), lane_y(lane_of(sub.queue)));
            // From the signaller's edge facing the waiter's lane to the waiter's facing edge.
            let (y0, y1) = if ya < yb {
                (ya + BLOCK, yb)
            } else {
                (ya, yb + BLOCK)
            };
            let _ = writeln!(
                out,
                r##"<path class="wait" d="M{:.2},{y0:.1} L{:.2},{y1:.1}" stroke="#444" stroke-width="1.2" fill="none" marker-end="url(#arrow)"><title>#{s} waits for {} signal {} (#{from})</title></path>"##,
                x(a.end_ms),
                x(b.start_ms),
                queue_name(w.queue),
                w.signal
            );
        }
    }
    let legend_y = TOP + LANE * lanes.len() as f64 + 22.0;
    let _ = write!(
        out,
        r##"<text x="8" y="{legend_y:.1}" fill="#333">colour = frame</text>"##
    );
    for f in 0..schedule.frames {
        let lx = 110.0 + 70.0 * f as f64;
        let _ = write!(
            out,
            r##"<rect x="{lx:.0}" y="{:.1}" width="14" height="12" fill="{}" stroke="#333" stroke-width="0.6"/><text x="{:.0}" y="{legend_y:.1}">frame {f}</text>"##,
            legend_y - 10.0,
            FRAME_COLOURS[f as usize % FRAME_COLOURS.len()],
            lx + 18.0
        );
    }
    let _ = writeln!(
        out,
        r##"<text x="{:.0}" y="{legend_y:.1}" fill="#333">dark notch = barriers before the pass · arrow = cross-queue wait · {} culled</text>"##,
        110.0 + 70.0 * schedule.frames as f64 + 10.0,
        schedule.culled.len()
    );
    out.push_str("</svg>\n");
    out
}

/// Pixels per time unit: the shortest non-empty block gets [`UNIT_PX`], unless that makes the
/// picture wider than [`MAX_WIDTH`].
fn px_per_unit(timeline: &Timeline, gpu_ms: &[f64]) -> f64 {
    let shortest = gpu_ms
        .iter()
        .copied()
        .filter(|t| *t > 0.0)
        .fold(f64::INFINITY, f64::min);
    if !shortest.is_finite() || timeline.makespan_ms <= 0.0 {
        return UNIT_PX;
    }
    (UNIT_PX / shortest).min(MAX_WIDTH / timeline.makespan_ms)
}

/// As much of `name` as fits `width` pixels (about 6 px a character), with an ellipsis when cut.
fn fit_label(name: &str, width: f64) -> String {
    let fits = (width / 6.0).floor() as usize;
    let count = name.chars().count();
    if count <= fits {
        name.to_string()
    } else if fits >= 3 {
        name.chars().take(fits - 1).chain(['…']).collect()
    } else {
        String::new()
    }
}

/// `s` safe in XML and HTML text and attributes.
pub(super) fn escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn labels_fit_or_are_cut_with_an_ellipsis() {
        assert_eq!(fit_label("tonemap", 60.0), "tonemap");
        assert_eq!(fit_label("tonemap_upsample", 30.0), "tone…");
        assert_eq!(fit_label("tonemap", 12.0), "");
    }

    /// Measured times size the blocks: a pass twice as long is drawn twice as wide.
    #[test]
    fn measured_times_size_the_blocks() {
        let frame = r#"Frame(
            name: "two", resolution: (64, 64), outputs: ["out"],
            resources: [Texture(name: "mid", format: "rgba8unorm"), Texture(name: "out", format: "rgba8unorm", lifetime: Imported)],
            passes: [
                Pass(name: "first", kind: "clear", writes: [(resource: "mid", usage: ColorAttachment)]),
                Pass(name: "second", kind: "blit", reads: [(resource: "mid", usage: Sampled)], writes: [(resource: "out", usage: ColorAttachment)]),
            ],
        )"#;
        let c = crate::compile_source("two.ron", frame, &crate::Options::default()).unwrap();
        // first: 1 ms, second: 2 ms, in every unrolled frame.
        let times: Vec<f64> = c
            .schedule
            .submissions
            .iter()
            .map(|s| {
                if c.graph.pass(s.pass).name.as_str() == "first" {
                    1.0
                } else {
                    2.0
                }
            })
            .collect();
        let svg = to_svg(&c.graph, &c.schedule, Some(&times));
        // Each block's first rect is the block itself.
        let widths: Vec<f64> = svg
            .split(r#"<g class="block""#)
            .skip(1)
            .filter_map(|block| {
                block
                    .split(r#"width=""#)
                    .nth(1)?
                    .split('"')
                    .next()?
                    .parse()
                    .ok()
            })
            .collect();
        assert_eq!(widths.len(), times.len(), "{svg}");
        for (w, t) in widths.iter().zip(&times) {
            assert!((w - widths[0] * t).abs() < 0.05, "{widths:?} for {times:?}");
        }
        assert!(svg.contains(" ms makespan"), "{svg}");
    }

    #[test]
    fn escape_makes_names_safe_in_xml() {
        assert_eq!(escape(r#"a<b>&"c""#), "a&lt;b&gt;&amp;&quot;c&quot;");
    }
}
