//! Colour ramps and the legend that reads them: a vertical bar from 0 (bottom) to a top
//! value, ticked at round numbers with their values written beside, an optional bound drawn
//! across it as a line with its label; values over the bound take one colour of their own
//! (magenta) so that violations stand out in a heatmap.

use image::Rgb;

use super::canvas::{Canvas, Rect};
use super::font::text_height;

/// The colour of values over the bound.
pub const OVER: Rgb<u8> = Rgb([255, 0, 255]);
/// The bound line and tick colour.
pub const INK: Rgb<u8> = Rgb([235, 235, 235]);

/// A piecewise-linear colour ramp through evenly spaced stops.
#[derive(Debug, Clone, PartialEq)]
pub struct Ramp {
    stops: Vec<Rgb<u8>>,
}

impl Ramp {
    pub fn new(stops: Vec<Rgb<u8>>) -> Ramp {
        assert!(!stops.is_empty(), "a ramp has a colour");
        Ramp { stops }
    }

    /// Black through blue, teal and yellow-green to pale yellow (viridis-like: brightness
    /// grows with the value, so the ramp reads in gray too, and none of it is magenta).
    pub fn heat() -> Ramp {
        Ramp::new(vec![
            Rgb([0, 0, 0]),
            Rgb([40, 20, 120]),
            Rgb([30, 120, 140]),
            Rgb([110, 200, 80]),
            Rgb([250, 240, 140]),
        ])
    }

    /// The colour at `t` in [0, 1] (clamped; NaN reads as 0).
    pub fn at(&self, t: f64) -> Rgb<u8> {
        let t = if t.is_nan() { 0.0 } else { t.clamp(0.0, 1.0) };
        let n = self.stops.len() - 1;
        if n == 0 {
            return self.stops[0];
        }
        let x = t * n as f64;
        let i = (x.floor() as usize).min(n - 1);
        let f = x - i as f64;
        let (a, b) = (self.stops[i].0, self.stops[i + 1].0);
        let mix =
            |k: usize| (f64::from(a[k]) + (f64::from(b[k]) - f64::from(a[k])) * f).round() as u8;
        Rgb([mix(0), mix(1), mix(2)])
    }
}

/// A value scale: 0 … `top`, with an optional bound past which values are [`OVER`].
#[derive(Debug, Clone, PartialEq)]
pub struct Scale {
    pub ramp: Ramp,
    pub top: f64,
    pub bound: Option<f64>,
}

impl Scale {
    /// The heat ramp over 0 … max(`observed`, `bound`) (at least a tiny positive top, so
    /// that an all-exact map still has a scale).
    pub fn errors(observed: f64, bound: f64) -> Scale {
        let top = observed.max(bound);
        Scale {
            ramp: Ramp::heat(),
            top: if top.is_finite() && top > 0.0 {
                top
            } else {
                1.0
            },
            bound: Some(bound),
        }
    }

    /// The colour of `v`.
    pub fn color(&self, v: f64) -> Rgb<u8> {
        match self.bound {
            Some(b) if v > b + 1e-9 => OVER,
            _ => self.ramp.at(v / self.top),
        }
    }

    /// Round tick values from 0 to at most `top`: steps of 1, 2 or 5 × 10^k, about five.
    pub fn ticks(&self) -> Vec<f64> {
        nice_ticks(self.top, 5)
    }

    /// The row of `bar` where `v` lies (0 at the bottom row, `top` at the top row).
    pub fn row_of(&self, bar: Rect, v: f64) -> i64 {
        let span = f64::from(bar.h.saturating_sub(1));
        bar.bottom() - 1 - ((v / self.top).clamp(0.0, 1.0) * span).round() as i64
    }

    /// Draws the bar in `bar` with ticks and their values to its right, the bound as a line
    /// across it labelled `bound`, and `unit` above it.
    pub fn draw(&self, canvas: &mut Canvas, bar: Rect, unit: &str) {
        let span = f64::from(bar.h.saturating_sub(1)).max(1.0);
        for row in 0..bar.h {
            let v = f64::from(bar.h - 1 - row) / span * self.top;
            canvas.fill(
                Rect::new(bar.x, bar.y + i64::from(row), bar.w, 1),
                self.color(v),
            );
        }
        canvas.outline(
            Rect::new(bar.x - 1, bar.y - 1, bar.w + 2, bar.h + 2),
            Rgb([90, 90, 90]),
        );
        let half = i64::from(text_height(1)) / 2;
        canvas.text(bar.x, bar.y - 2 - 2 * half - 4, unit, 1, INK);
        let label_x = bar.right() + 8;
        let bound_row = self.bound.map(|b| self.row_of(bar, b));
        for t in self.ticks() {
            let y = self.row_of(bar, t);
            canvas.fill(Rect::new(bar.right() + 1, y, 4, 1), INK);
            // The bound's own value is written at its line; a tick label it would meet is
            // left out (its mark stays).
            if bound_row.is_none_or(|b| (y - b).abs() > i64::from(text_height(1))) {
                canvas.text(label_x, y - half, &number(t), 1, INK);
            }
        }
        if let (Some(b), Some(y)) = (self.bound, bound_row) {
            canvas.fill(Rect::new(bar.x - 4, y, bar.w + 8, 1), INK);
            canvas.text(bar.x - 4 - 8 * 5 - 2, y - half, "bound", 1, INK);
            canvas.text(label_x, y - half, &number(b), 1, INK);
        }
    }
}

/// Round tick values from 0 to at most `top` (positive), about `about` of them: steps of 1,
/// 2 or 5 × 10^k.
pub fn nice_ticks(top: f64, about: usize) -> Vec<f64> {
    if !(top.is_finite() && top > 0.0) {
        return vec![0.0];
    }
    let raw = top / about.max(1) as f64;
    let mag = 10f64.powf(raw.log10().floor());
    let step = [1.0, 2.0, 5.0, 10.0]
        .into_iter()
        .map(|m| m * mag)
        .find(|s| *s >= raw)
        .unwrap_or(10.0 * mag);
    let n = (top / step + 1e-9).floor() as usize;
    (0..=n).map(|i| i as f64 * step).collect()
}

/// A tick value in few characters: integers bare, small values with up to three decimals.
pub fn number(v: f64) -> String {
    if (v == v.round() && v.abs() < 1e7) || v.abs() >= 100.0 {
        format!("{v:.0}")
    } else if v.abs() >= 1.0 {
        let s = format!("{v:.2}");
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        let s = format!("{v:.3}");
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_ramp_runs_from_its_first_stop_to_its_last() {
        let r = Ramp::heat();
        assert_eq!(r.at(0.0), Rgb([0, 0, 0]));
        assert_eq!(r.at(1.0), Rgb([250, 240, 140]));
        assert_eq!(r.at(2.0), r.at(1.0));
        assert_eq!(r.at(f64::NAN), r.at(0.0));
    }

    #[test]
    fn values_over_the_bound_are_magenta_and_the_rest_on_the_ramp() {
        let s = Scale::errors(2.0, 0.5);
        assert_eq!(s.top, 2.0);
        assert_eq!(s.color(0.0), Rgb([0, 0, 0]));
        assert_eq!(s.color(0.5), Ramp::heat().at(0.25));
        assert_eq!(s.color(0.51), OVER);
        let exact = Scale::errors(0.0, 0.0);
        assert_eq!(exact.top, 1.0);
    }

    #[test]
    fn ticks_are_round_and_within_the_scale() {
        let s = |top: f64| Scale {
            ramp: Ramp::heat(),
            top,
            bound: None,
        };
        assert_eq!(
            s(1.0).ticks(),
            vec![0.0, 0.2, 0.4, 0.6000000000000001, 0.8, 1.0]
        );
        assert_eq!(s(63.5).ticks(), vec![0.0, 20.0, 40.0, 60.0]);
        assert_eq!(
            s(0.5).ticks(),
            vec![0.0, 0.1, 0.2, 0.30000000000000004, 0.4, 0.5]
        );
        assert_eq!(number(0.30000000000000004), "0.3");
        assert_eq!(number(63.5), "63.5");
        assert_eq!(number(20.0), "20");
    }

    #[test]
    fn the_bar_puts_zero_at_the_bottom_and_the_top_at_the_top() {
        let s = Scale::errors(4.0, 1.0);
        let bar = Rect::new(50, 20, 10, 101);
        assert_eq!(s.row_of(bar, 0.0), 120);
        assert_eq!(s.row_of(bar, 4.0), 20);
        assert_eq!(s.row_of(bar, 1.0), 95);
        let mut c = Canvas::new(200, 160, Rgb([20, 20, 20]));
        s.draw(&mut c, bar, "LSB");
        assert_eq!(c.get(52, 120), Some(Rgb([0, 0, 0])));
        assert_eq!(c.get(52, 20), Some(OVER));
        assert_eq!(c.get(52, 95), Some(INK), "the bound line");
    }
}
