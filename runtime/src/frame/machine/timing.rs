//! The frame-time model: regions assigned to the renderers, each renderer's clocks summed
//! per stage, the busiest renderer's total the frame time; the graphics processors' and the
//! ring's times beside it, capping frames/s only where longer (the three stages overlap from
//! one frame to the next, as Pixel-Planes 5 pipelined them).
//!
//! Assignment: longest processing time first — regions by their clocks, largest first, each
//! to the renderer with the fewest clocks so far (lowest index on ties). The seed does not say
//! how regions were dealt out; Pixel-Planes 5's renderers could be given any part of the
//! screen, and every region's clocks are known before it runs (the programs' clocks are
//! static), so the graphics processors could balance them. LPT is within 4/3 of the best
//! assignment, and on a uniform frame (80 equal regions, 16 renderers) it gives each renderer
//! 5, the paper's arithmetic.

use ppsl_compiler::arch::Machine;

/// One region's clocks per stage.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct RegionClocks {
    /// The geometry pass (`None`: not modeled — the reference geometry source).
    pub raster: Option<u64>,
    /// The shading passes' programs.
    pub shade: u64,
    /// Setting each pass's enable from the material ids.
    pub select: u64,
    /// Block moves (saving and reloading the G-buffer) and the readout of output codes.
    pub transfer: u64,
}

impl RegionClocks {
    pub fn total(&self) -> u64 {
        self.raster.unwrap_or(0) + self.shade + self.select + self.transfer
    }
}

/// The modeled times of a frame, in µs.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct FrameTime {
    /// The renderer that regions were given to, per region.
    pub renderer_of: Vec<usize>,
    /// The busiest renderer and its regions.
    pub busiest: usize,
    pub busiest_regions: usize,
    /// The busiest renderer's stages (raster `None` when not modeled).
    pub raster_us: Option<f64>,
    pub shade_us: f64,
    pub select_us: f64,
    pub transfer_us: f64,
    /// The busiest renderer's total.
    pub frame_us: f64,
    /// The graphics processors' transform and setup time.
    pub gp_us: f64,
    /// Moving the frame's 3 bytes a pixel over the ring to the frame buffer.
    pub ring_us: f64,
    /// `1e6 / max(frame_us, gp_us, ring_us)`.
    pub fps: f64,
    /// Which stage limits frames/s: `renderers`, `graphics processors` or `ring`.
    pub limit: &'static str,
}

/// Longest processing time first: per region, its renderer.
pub fn assign(totals: &[u64], renderers: usize) -> Vec<usize> {
    let renderers = renderers.max(1);
    let mut order: Vec<usize> = (0..totals.len()).collect();
    order.sort_by(|&a, &b| totals[b].cmp(&totals[a]).then(a.cmp(&b)));
    let mut load = vec![0u64; renderers];
    let mut out = vec![0; totals.len()];
    for k in order {
        let r = (0..renderers).min_by_key(|&r| (load[r], r)).unwrap_or(0);
        load[r] += totals[k];
        out[k] = r;
    }
    out
}

/// The frame time of regions with `clocks` on `machine` for a frame of `triangles` and
/// `pixels`.
pub fn frame_time(
    machine: &Machine,
    clocks: &[RegionClocks],
    triangles: usize,
    pixels: usize,
) -> FrameTime {
    let renderers = machine.renderers as usize;
    let totals: Vec<u64> = clocks.iter().map(RegionClocks::total).collect();
    let renderer_of = assign(&totals, renderers);
    let mut sums = vec![RegionClocks::default(); renderers.max(1)];
    let mut regions = vec![0usize; renderers.max(1)];
    for (c, &r) in clocks.iter().zip(&renderer_of) {
        let s = &mut sums[r];
        s.raster = match (s.raster, c.raster) {
            (None, None) => None,
            (a, b) => Some(a.unwrap_or(0) + b.unwrap_or(0)),
        };
        s.shade += c.shade;
        s.select += c.select;
        s.transfer += c.transfer;
        regions[r] += 1;
    }
    let busiest = (0..sums.len())
        .max_by_key(|&r| (sums[r].total(), std::cmp::Reverse(r)))
        .unwrap_or(0);
    let b = sums[busiest];
    let us = |c: u64| machine.clocks_to_us(c);
    let frame_us = us(b.total());
    let gp_us =
        triangles as f64 * machine.gp_us_per_triangle / f64::from(machine.graphics_processors);
    let ring_us = pixels as f64 * 3.0 / machine.ring_mbytes_per_s;
    let (worst, limit) = [
        (frame_us, "renderers"),
        (gp_us, "graphics processors"),
        (ring_us, "ring"),
    ]
    .into_iter()
    .fold(
        (0.0, "renderers"),
        |best, x| if x.0 > best.0 { x } else { best },
    );
    FrameTime {
        renderer_of,
        busiest,
        busiest_regions: regions[busiest],
        raster_us: b.raster.map(us),
        shade_us: us(b.shade),
        select_us: us(b.select),
        transfer_us: us(b.transfer),
        frame_us,
        gp_us,
        ring_us,
        fps: if worst > 0.0 {
            1e6 / worst
        } else {
            f64::INFINITY
        },
        limit,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn equal_regions_go_five_to_a_renderer() {
        let r = assign(&[100; 80], 16);
        for k in 0..16 {
            assert_eq!(r.iter().filter(|&&x| x == k).count(), 5);
        }
    }

    #[test]
    fn longest_first_balances_a_skewed_frame() {
        // 7, 5, 4, 3, 2, 1 on two renderers: LPT gives 7+2+1 = 10 and 5+4+3 = 12.
        let totals = [1, 2, 3, 4, 5, 7];
        let r = assign(&totals, 2);
        let load = |k| {
            (0..6)
                .filter(|&i| r[i] == k)
                .map(|i| totals[i])
                .sum::<u64>()
        };
        assert_eq!((load(0), load(1)), (10, 12));
    }

    #[test]
    fn the_slowest_stage_caps_frames_per_second() {
        let m = Machine::default();
        let c = vec![
            RegionClocks {
                raster: None,
                shade: 4000,
                select: 0,
                transfer: 0,
            };
            80
        ];
        // 5 × 4000 clocks = 500 µs on the renderers; the ring moves 1280·1024·3 bytes at
        // 640 MB/s in 6144 µs: the ring limits.
        let t = frame_time(&m, &c, 0, 1280 * 1024);
        assert_eq!(t.frame_us, 500.0);
        assert_eq!(t.ring_us, 6144.0);
        assert_eq!(t.limit, "ring");
        assert!((t.fps - 1e6 / 6144.0).abs() < 1e-9);
        assert_eq!(t.raster_us, None);
    }
}
