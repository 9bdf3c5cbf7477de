//! Image windows: the region a crop or tile render covers, and the tile
//! grid of `--tile I/N`.
//!
//! Convention: pixel coordinates of the full image, origin at the top-left
//! corner, x to the right, y down; a window `[x0, x1) × [y0, y1)` is
//! half-open (`x1`, `y1` excluded), so `0,0,W,H` is the whole image and
//! adjacent windows share no pixel.

use std::fmt;

/// A half-open pixel rectangle `[x0, x1) × [y0, y1)` of the full image
/// (pixels, origin top-left).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct Window {
    pub x0: u32,
    pub y0: u32,
    pub x1: u32,
    pub y1: u32,
}

impl Window {
    /// The whole `width × height` image.
    pub fn full(width: u32, height: u32) -> Self {
        Window {
            x0: 0,
            y0: 0,
            x1: width,
            y1: height,
        }
    }

    /// Width, pixels (`x1 − x0`).
    pub fn width(&self) -> u32 {
        self.x1 - self.x0
    }

    /// Height, pixels (`y1 − y0`).
    pub fn height(&self) -> u32 {
        self.y1 - self.y0
    }

    /// Pixel count (`width · height`).
    pub fn pixels(&self) -> usize {
        self.width() as usize * self.height() as usize
    }

    /// Whether no pixel is inside (`x1 ≤ x0` or `y1 ≤ y0`).
    pub fn is_empty(&self) -> bool {
        self.x1 <= self.x0 || self.y1 <= self.y0
    }

    /// Whether the window lies inside a `width × height` image.
    pub fn fits(&self, width: u32, height: u32) -> bool {
        self.x1 <= width && self.y1 <= height
    }

    /// Whether the two windows share a pixel.
    pub fn overlaps(&self, o: &Window) -> bool {
        self.x0 < o.x1 && o.x0 < self.x1 && self.y0 < o.y1 && o.y0 < self.y1
    }

    /// The window grown by `margin` pixels on every side, clipped to the
    /// `width × height` image.
    pub fn grown(&self, margin: u32, width: u32, height: u32) -> Window {
        Window {
            x0: self.x0.saturating_sub(margin),
            y0: self.y0.saturating_sub(margin),
            x1: self.x1.saturating_add(margin).min(width),
            y1: self.y1.saturating_add(margin).min(height),
        }
    }

    /// Parses `X0,Y0,X1,Y1` (four non-negative integers).
    pub fn parse(s: &str) -> Result<Window, String> {
        let v: Vec<&str> = s.split(',').map(str::trim).collect();
        if v.len() != 4 {
            return Err(format!(
                "'{s}' is not X0,Y0,X1,Y1 (four pixel coordinates, half-open, origin top-left)"
            ));
        }
        let mut n = [0u32; 4];
        for (slot, item) in n.iter_mut().zip(&v) {
            *slot = item
                .parse()
                .map_err(|_| format!("'{item}' in '{s}' is not a non-negative integer"))?;
        }
        Ok(Window {
            x0: n[0],
            y0: n[1],
            x1: n[2],
            y1: n[3],
        })
    }
}

impl fmt::Display for Window {
    /// `X0,Y0,X1,Y1`, as `--crop` takes it and tiles record it.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{},{},{},{}", self.x0, self.y0, self.x1, self.y1)
    }
}

/// The grid of `n` tiles over a `width × height` image: `(columns, rows)`
/// with `columns · rows = n`, the factor pair whose tiles are closest to
/// square (smallest `|ln(tile aspect)|`, tile aspect =
/// `(width / columns) / (height / rows)`; ties: more columns).
pub fn tile_grid(n: u32, width: u32, height: u32) -> (u32, u32) {
    let mut best = (n, 1);
    let mut best_cost = f64::INFINITY;
    for cols in 1..=n {
        if !n.is_multiple_of(cols) {
            continue;
        }
        let rows = n / cols;
        let aspect = (width as f64 / cols as f64) / (height as f64 / rows as f64);
        let cost = aspect.ln().abs();
        if cost <= best_cost + 1e-12 {
            best = (cols, rows);
            best_cost = cost;
        }
    }
    best
}

/// Tile `i` (0-based, row-major from the top-left: `i = row · columns +
/// column`) of `n` tiles of [`tile_grid`]. Column `c` spans
/// `[floor(c · width / columns), floor((c + 1) · width / columns))`, rows
/// likewise, so the tiles cover the image exactly once. `None` when
/// `i ≥ n`, `n = 0`, or a tile would be empty (more columns than pixels).
pub fn tile(i: u32, n: u32, width: u32, height: u32) -> Option<Window> {
    if n == 0 || i >= n {
        return None;
    }
    let (cols, rows) = tile_grid(n, width, height);
    let (c, r) = (i % cols, i / cols);
    let edge =
        |k: u32, count: u32, len: u32| (u64::from(k) * u64::from(len) / u64::from(count)) as u32;
    let w = Window {
        x0: edge(c, cols, width),
        x1: edge(c + 1, cols, width),
        y0: edge(r, rows, height),
        y1: edge(r + 1, rows, height),
    };
    (!w.is_empty()).then_some(w)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn grid_is_most_square() {
        assert_eq!(tile_grid(4, 64, 48), (2, 2));
        assert_eq!(tile_grid(4, 400, 50), (4, 1));
        assert_eq!(tile_grid(6, 640, 360), (3, 2));
        assert_eq!(tile_grid(1, 10, 10), (1, 1));
        assert_eq!(tile_grid(7, 100, 100), (7, 1));
    }

    #[test]
    fn tiles_cover_the_image_exactly_once() {
        for (w, h) in [(64, 48), (17, 5), (640, 360), (3, 101)] {
            for n in 1..=12 {
                let mut count = vec![0u32; (w * h) as usize];
                let mut all = true;
                for i in 0..n {
                    match tile(i, n, w, h) {
                        Some(t) => {
                            assert!(t.fits(w, h));
                            for y in t.y0..t.y1 {
                                for x in t.x0..t.x1 {
                                    count[(y * w + x) as usize] += 1;
                                }
                            }
                        }
                        None => all = false,
                    }
                }
                if all {
                    assert!(count.iter().all(|&c| c == 1), "{w}x{h} n={n}");
                }
            }
        }
        assert_eq!(tile(4, 4, 64, 48), None);
        assert_eq!(tile(0, 0, 64, 48), None);
        assert_eq!(
            tile(3, 4, 64, 48),
            Some(Window {
                x0: 32,
                y0: 24,
                x1: 64,
                y1: 48
            })
        );
    }

    #[test]
    fn parse_and_print_round_trip() {
        let w = Window::parse("1, 2,30,40").unwrap();
        assert_eq!(w.to_string(), "1,2,30,40");
        assert!(Window::parse("1,2,3").is_err());
        assert!(Window::parse("1,2,3,-4").is_err());
        assert!(w.overlaps(&Window::parse("29,39,31,41").unwrap()));
        assert!(!w.overlaps(&Window::parse("30,2,31,40").unwrap()));
        assert_eq!(w.grown(5, 32, 100), Window::parse("0,0,32,45").unwrap());
    }
}
