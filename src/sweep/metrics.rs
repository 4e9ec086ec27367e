//! Error against a reference image (FLIP, PSNR) and the Pareto front of cost against error.

use fg_passes::RgbaImage;

/// The error of one image (or several pooled: the cameras of one point) against its reference.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ImageError {
    /// FLIP per pixel, every image's pixels after the other.
    flip: Vec<f32>,
    squared_error_sum: f64,
    channels: u64,
}

impl ImageError {
    /// The error of `images` against `references`, pair by pair, pooled.
    pub fn between(images: &[RgbaImage], references: &[RgbaImage]) -> Result<ImageError, String> {
        let mut error = ImageError::default();
        for (image, reference) in images.iter().zip(references) {
            error.add(image, reference)?;
        }
        Ok(error)
    }

    /// Adds `test` against `reference`; sizes must match.
    pub fn add(&mut self, test: &RgbaImage, reference: &RgbaImage) -> Result<(), String> {
        let map = test.flip_map(reference).map_err(|e| format!("FLIP: {e}"))?;
        self.flip.extend(map);
        for (a, b) in test
            .pixels
            .chunks_exact(4)
            .zip(reference.pixels.chunks_exact(4))
        {
            for c in 0..3 {
                let d = f64::from(a[c]) - f64::from(b[c]);
                self.squared_error_sum += d * d;
            }
            self.channels += 3;
        }
        Ok(())
    }

    pub fn flip_mean(&self) -> f64 {
        if self.flip.is_empty() {
            return 0.0;
        }
        self.flip.iter().map(|&e| f64::from(e)).sum::<f64>() / self.flip.len() as f64
    }

    /// The 99th percentile of per-pixel FLIP (nearest rank).
    pub fn flip_p99(&self) -> f64 {
        if self.flip.is_empty() {
            return 0.0;
        }
        let mut sorted = self.flip.clone();
        sorted.sort_by(f32::total_cmp);
        let rank = ((0.99 * sorted.len() as f64).ceil() as usize).clamp(1, sorted.len());
        f64::from(sorted[rank - 1])
    }

    /// PSNR of the RGB channels in dB; infinite for identical images.
    pub fn psnr(&self) -> f64 {
        if self.channels == 0 || self.squared_error_sum == 0.0 {
            return f64::INFINITY;
        }
        let mse = self.squared_error_sum / self.channels as f64;
        10.0 * (255.0 * 255.0 / mse).log10()
    }
}

/// Which points are on the Pareto front of (cost, error), both lower is better: no other point
/// is at most as costly and at most as wrong, and better in one. Ties are all kept.
pub fn pareto(points: &[(f64, f64)]) -> Vec<bool> {
    points
        .iter()
        .map(|&(cost, error)| {
            !points
                .iter()
                .any(|&(c, e)| c <= cost && e <= error && (c < cost || e < error))
        })
        .collect()
}

/// The knee of a Pareto front: the front point farthest below the chord from its cheapest point
/// to its most accurate one, in cost and error scaled to that chord's extent (the point after
/// which more cost buys the least). `None` for fronts of fewer than three points.
pub fn knee(front: &[(f64, f64)]) -> Option<usize> {
    let cheapest = (0..front.len()).min_by(|&a, &b| front[a].0.total_cmp(&front[b].0))?;
    let best = (0..front.len()).min_by(|&a, &b| front[a].1.total_cmp(&front[b].1))?;
    let (c0, e0) = front[cheapest];
    let (c1, e1) = front[best];
    let (dc, de) = (c1 - c0, e0 - e1);
    if front.len() < 3 || dc <= 0.0 || de <= 0.0 {
        return None;
    }
    // Scaled so the chord runs from (0, 1) to (1, 0): a point's distance below it is 1 - x - y.
    (0..front.len())
        .filter(|&i| i != cheapest && i != best)
        .map(|i| (i, 1.0 - (front[i].0 - c0) / dc - (front[i].1 - e1) / de))
        .filter(|&(_, below)| below > 1e-6)
        .max_by(|a, b| a.1.total_cmp(&b.1))
        .map(|(i, _)| i)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn image(value: u8) -> RgbaImage {
        RgbaImage {
            width: 8,
            height: 8,
            pixels: [value, value, value, 255].repeat(64),
        }
    }

    #[test]
    fn identical_images_have_no_error_and_infinite_psnr() {
        let mut error = ImageError::default();
        error.add(&image(100), &image(100)).unwrap();
        assert_eq!(error.flip_mean(), 0.0);
        assert_eq!(error.flip_p99(), 0.0);
        assert_eq!(error.psnr(), f64::INFINITY);
    }

    #[test]
    fn psnr_follows_the_mean_squared_error() {
        let mut error = ImageError::default();
        error.add(&image(110), &image(100)).unwrap();
        // MSE 100: 10 log10(255^2 / 100) = 28.13 dB.
        assert!((error.psnr() - 28.1308).abs() < 1e-3, "{}", error.psnr());
        assert!(error.flip_mean() > 0.0 && error.flip_p99() >= error.flip_mean());
    }

    #[test]
    fn a_larger_difference_has_a_larger_flip_error() {
        let (mut small, mut large) = (ImageError::default(), ImageError::default());
        small.add(&image(105), &image(100)).unwrap();
        large.add(&image(160), &image(100)).unwrap();
        assert!(large.flip_mean() > small.flip_mean());
    }

    #[test]
    fn sizes_must_match() {
        let mut other = image(1);
        other.width = 4;
        other.pixels.truncate(4 * 8 * 4);
        assert!(ImageError::default().add(&other, &image(1)).is_err());
    }

    #[test]
    fn the_knee_is_where_more_cost_stops_paying() {
        // Error falls fast until cost 2, then slowly: the knee is the point at cost 2.
        let front = [(1.0, 0.5), (2.0, 0.1), (4.0, 0.05), (8.0, 0.0)];
        assert_eq!(knee(&front), Some(1));
        // A straight front has no knee.
        assert_eq!(
            knee(&[(1.0, 0.3), (2.0, 0.2), (3.0, 0.1), (4.0, 0.0)]),
            None
        );
        assert_eq!(knee(&[(1.0, 0.3), (4.0, 0.0)]), None);
    }

    #[test]
    fn the_front_keeps_the_points_nothing_beats() {
        let points = [(1.0, 0.5), (2.0, 0.2), (2.5, 0.3), (3.0, 0.0), (1.0, 0.6)];
        assert_eq!(pareto(&points), [true, true, false, true, false]);
    }
}
