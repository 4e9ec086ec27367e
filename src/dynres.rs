//! `fgc run --gpu-budget MS`: the dynamic-resolution controller. After every frame it compares
//! the frame's measured GPU time (the sum of its passes' timestamps) with the budget and steps
//! the scale the executor renders the next frame at.
//!
//! The step is proportional: the scene passes cost about the rendered pixels, scale squared, so
//! the scale that would meet the budget is `scale / sqrt(time / budget)`; the controller moves
//! half of the way there (the post passes run at full size whatever the scale, and one frame's
//! time is noisy). Inside a hysteresis band around the budget (over it by at most `BAND`, under
//! it by at most `2 BAND`) it holds, so a frame near its budget does not oscillate. The scale
//! stays in [0.5, 1]. The run's first frame (once-only work, the cold shadow cache) is not fed.

use fg_passes::MIN_SCALE;

/// Hold while the time is within (1 - 2 BAND, 1 + BAND) of the budget: a frame may go a little
/// over before it is made smaller, and must be clearly under before it is made larger.
pub const BAND: f64 = 0.1;
/// The share of the step to the scale that would meet the budget taken each frame.
pub const GAIN: f64 = 0.5;

#[derive(Clone, Debug)]
pub struct Controller {
    budget_ms: f64,
    scale: f32,
}

impl Controller {
    /// Starting at `scale` (clamped to [0.5, 1]), for a budget of `budget_ms` (> 0).
    pub fn new(budget_ms: f64, scale: f32) -> Controller {
        Controller {
            budget_ms,
            scale: scale.clamp(MIN_SCALE, 1.0),
        }
    }

    pub fn scale(&self) -> f32 {
        self.scale
    }

    /// The scale of the next frame after a frame that took `gpu_ms` (None or not a positive
    /// finite time: no measurement, the scale holds).
    pub fn update(&mut self, gpu_ms: Option<f64>) -> f32 {
        let Some(ms) = gpu_ms.filter(|ms| ms.is_finite() && *ms > 0.0) else {
            return self.scale;
        };
        let ratio = ms / self.budget_ms;
        if !(1.0 - 2.0 * BAND..=1.0 + BAND).contains(&ratio) {
            let current = self.scale as f64;
            let meets = current / ratio.sqrt();
            let next = current + GAIN * (meets - current);
            self.scale = (next as f32).clamp(MIN_SCALE, 1.0);
        }
        self.scale
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn over_budget_lowers_the_scale_under_it_raises_it_and_near_it_holds() {
        let mut c = Controller::new(10.0, 1.0);
        // 4x over: the scale that meets it is 0.5; half the way is 0.75.
        assert_eq!(c.update(Some(40.0)), 0.75);
        // Inside the band (8..11 ms): held.
        assert_eq!(c.update(Some(10.9)), 0.75);
        assert_eq!(c.update(Some(8.1)), 0.75);
        // Well under: raised toward 0.75 / sqrt(0.5), clamped at 1.
        let raised = c.update(Some(5.0));
        assert!(raised > 0.75 && raised <= 1.0, "{raised}");
        assert_eq!(Controller::new(10.0, 1.0).update(Some(1.0)), 1.0);
    }

    #[test]
    fn the_scale_stays_in_half_to_one_and_holds_without_a_measurement() {
        let mut c = Controller::new(1.0, 0.7);
        for _ in 0..20 {
            c.update(Some(1000.0));
        }
        assert_eq!(c.scale(), MIN_SCALE);
        assert_eq!(c.update(None), MIN_SCALE);
        assert_eq!(c.update(Some(f64::NAN)), MIN_SCALE);
        assert_eq!(c.update(Some(0.0)), MIN_SCALE);
        assert_eq!(Controller::new(1.0, 0.1).scale(), MIN_SCALE);
    }

    #[test]
    fn a_time_that_follows_the_pixels_settles_inside_the_band() {
        // A frame costing 2 ms fixed plus 30 ms at full resolution, scaled by pixels, against 16 ms.
        let cost = |s: f32| 2.0 + 30.0 * (s as f64) * (s as f64);
        let mut c = Controller::new(16.0, 1.0);
        for _ in 0..30 {
            let s = c.scale();
            c.update(Some(cost(s)));
        }
        let ratio = cost(c.scale()) / 16.0;
        assert!(
            ratio < 1.0 + BAND && ratio > 1.0 - 2.0 * BAND,
            "{ratio} at {}",
            c.scale()
        );
    }
}
