//! The machine's regions and the binning of primitives into them: the screen is cut into
//! tiles of one SIMD array each (128 × 128 on Pixel-Planes 5), the last column and row
//! partial when the screen is not a multiple. Both backends use this one binning: the
//! machine runs one region per array pass; the CPU rasterizes and shades region by region,
//! in parallel.

/// A rectangle of pixels, half-open: `x0 ≤ x < x1`, `y0 ≤ y < y1`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PixelRect {
    pub x0: i64,
    pub y0: i64,
    pub x1: i64,
    pub y1: i64,
}

impl PixelRect {
    pub fn is_empty(&self) -> bool {
        self.x0 >= self.x1 || self.y0 >= self.y1
    }

    pub fn intersect(&self, other: &PixelRect) -> PixelRect {
        PixelRect {
            x0: self.x0.max(other.x0),
            y0: self.y0.max(other.y0),
            x1: self.x1.min(other.x1),
            y1: self.y1.min(other.y1),
        }
    }

    pub fn width(&self) -> usize {
        (self.x1 - self.x0).max(0) as usize
    }

    pub fn height(&self) -> usize {
        (self.y1 - self.y0).max(0) as usize
    }

    pub fn area(&self) -> usize {
        self.width() * self.height()
    }
}

/// The region grid of a screen.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Regions {
    pub width: u32,
    pub height: u32,
    /// One region's size: the machine's array.
    pub region_width: u32,
    pub region_height: u32,
    pub columns: u32,
    pub rows: u32,
}

impl Regions {
    /// The regions of a `width × height` screen for an array of `region_width ×
    /// region_height` (all at least 1).
    pub fn new(width: u32, height: u32, region_width: u32, region_height: u32) -> Regions {
        let (rw, rh) = (region_width.max(1), region_height.max(1));
        Regions {
            width,
            height,
            region_width: rw,
            region_height: rh,
            columns: width.div_ceil(rw),
            rows: height.div_ceil(rh),
        }
    }

    pub fn count(&self) -> usize {
        self.columns as usize * self.rows as usize
    }

    /// Region `k` (row-major), clipped to the screen.
    pub fn rect(&self, k: usize) -> PixelRect {
        let (c, r) = (
            (k % self.columns as usize) as i64,
            (k / self.columns as usize) as i64,
        );
        let (rw, rh) = (i64::from(self.region_width), i64::from(self.region_height));
        PixelRect {
            x0: c * rw,
            y0: r * rh,
            x1: ((c + 1) * rw).min(i64::from(self.width)),
            y1: ((r + 1) * rh).min(i64::from(self.height)),
        }
    }

    pub fn screen(&self) -> PixelRect {
        PixelRect {
            x0: 0,
            y0: 0,
            x1: i64::from(self.width),
            y1: i64::from(self.height),
        }
    }

    /// The regions a pixel rectangle touches (row-major order).
    pub fn touched(&self, rect: &PixelRect) -> impl Iterator<Item = usize> + use<> {
        let r = rect.intersect(&self.screen());
        let (rw, rh) = (i64::from(self.region_width), i64::from(self.region_height));
        let columns = self.columns as usize;
        let (c0, c1, r0, r1) = if r.is_empty() {
            (0, 0, 0, 0)
        } else {
            (
                (r.x0 / rw) as usize,
                ((r.x1 - 1) / rw) as usize + 1,
                (r.y0 / rh) as usize,
                ((r.y1 - 1) / rh) as usize + 1,
            )
        };
        (r0..r1).flat_map(move |row| (c0..c1).map(move |col| row * columns + col))
    }

    /// Bins primitives by their pixel bounding rectangles: per region, the indices of the
    /// primitives that touch it, in primitive order (the order the depth tie-break follows).
    pub fn bin(&self, rects: impl IntoIterator<Item = PixelRect>) -> Vec<Vec<u32>> {
        let mut bins = vec![Vec::new(); self.count()];
        for (i, rect) in rects.into_iter().enumerate() {
            for k in self.touched(&rect) {
                bins[k].push(i as u32);
            }
        }
        bins
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_screen_not_a_multiple_gets_partial_regions() {
        let r = Regions::new(300, 130, 128, 128);
        assert_eq!((r.columns, r.rows, r.count()), (3, 2, 6));
        assert_eq!(
            r.rect(2),
            PixelRect {
                x0: 256,
                y0: 0,
                x1: 300,
                y1: 128
            }
        );
        assert_eq!(
            r.rect(5),
            PixelRect {
                x0: 256,
                y0: 128,
                x1: 300,
                y1: 130
            }
        );
        let total: usize = (0..r.count()).map(|k| r.rect(k).area()).sum();
        assert_eq!(total, 300 * 130);
    }

    #[test]
    fn binning_follows_the_rectangles_and_clips_to_the_screen() {
        let r = Regions::new(256, 256, 128, 128);
        let bins = r.bin([
            PixelRect {
                x0: 10,
                y0: 10,
                x1: 20,
                y1: 20,
            },
            PixelRect {
                x0: 120,
                y0: 100,
                x1: 130,
                y1: 140,
            },
            PixelRect {
                x0: -1_000_000,
                y0: -5,
                x1: 1_000_000,
                y1: 1,
            },
            PixelRect {
                x0: 300,
                y0: 0,
                x1: 400,
                y1: 10,
            },
        ]);
        assert_eq!(bins, vec![vec![0, 1, 2], vec![1, 2], vec![1], vec![1]]);
    }
}
