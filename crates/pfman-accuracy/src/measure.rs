//! Error figures of one 8-bit RGB image against another (the f64 reference
//! rendered to 8 bits), in 1/255 steps, and the error heat map.

/// Errors of one channel, or of all three together.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ChannelError {
    /// The largest |variant − reference| in 1/255 steps.
    pub max: u32,
    /// The mean |variant − reference| in 1/255 steps.
    pub mean: f64,
    /// 10·log10(255² / mean squared error), in dB; infinite for equal images.
    pub psnr: f64,
}

/// What a variant's image gets wrong, against the reference.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ErrorFigures {
    /// Over all three channels.
    pub all: ChannelError,
    /// Red, green, blue.
    pub channels: [ChannelError; 3],
    /// Pixels with some channel more than one step off, as a share of all
    /// pixels (0–1).
    pub share_over_one: f64,
    pub pixels: usize,
}

impl ErrorFigures {
    /// Whether the channels differ enough to be worth listing apart (some
    /// channel's max or mean is not the overall one's).
    pub fn channels_differ(&self) -> bool {
        self.channels
            .iter()
            .any(|c| c.max != self.all.max || (c.mean - self.all.mean).abs() > 0.005)
    }
}

fn channel(sum: u64, sq: u64, max: u32, n: usize) -> ChannelError {
    let n = n.max(1) as f64;
    let mse = sq as f64 / n;
    ChannelError {
        max,
        mean: sum as f64 / n,
        psnr: if mse == 0.0 {
            f64::INFINITY
        } else {
            10.0 * (255.0f64 * 255.0 / mse).log10()
        },
    }
}

/// The figures of `image` against `reference` (both RGB8, row-major, the same
/// size); `None` when the sizes differ.
pub fn compare(image: &[u8], reference: &[u8]) -> Option<ErrorFigures> {
    if image.len() != reference.len() || !image.len().is_multiple_of(3) {
        return None;
    }
    let pixels = image.len() / 3;
    let (mut sum, mut sq, mut max) = ([0u64; 3], [0u64; 3], [0u32; 3]);
    let mut over = 0usize;
    for (p, q) in image.chunks_exact(3).zip(reference.chunks_exact(3)) {
        let mut off = false;
        for c in 0..3 {
            let d = u32::from(p[c].abs_diff(q[c]));
            sum[c] += u64::from(d);
            sq[c] += u64::from(d * d);
            max[c] = max[c].max(d);
            off |= d > 1;
        }
        over += usize::from(off);
    }
    let channels = [0, 1, 2].map(|c| channel(sum[c], sq[c], max[c], pixels));
    let all = channel(
        sum.iter().sum(),
        sq.iter().sum(),
        max.into_iter().max().unwrap_or(0),
        pixels * 3,
    );
    Some(ErrorFigures {
        all,
        channels,
        share_over_one: over as f64 / pixels.max(1) as f64,
        pixels,
    })
}

/// The error at which the heat map's ramp saturates, in steps.
pub const HEAT_FULL: u32 = 16;

/// The heat map of `image` against `reference`: per pixel, its largest channel
/// error in steps on a ramp from black (exact) through blue (1 step), magenta,
/// orange to yellow-white ([`HEAT_FULL`] steps or more). RGB8, row-major.
pub fn heat_map(image: &[u8], reference: &[u8]) -> Vec<u8> {
    const STOPS: [(f64, [f64; 3]); 5] = [
        (0.0, [0.0, 0.0, 0.0]),
        (1.0, [40.0, 40.0, 200.0]),
        (4.0, [200.0, 40.0, 180.0]),
        (8.0, [250.0, 140.0, 30.0]),
        (HEAT_FULL as f64, [255.0, 255.0, 200.0]),
    ];
    image
        .chunks_exact(3)
        .zip(reference.chunks_exact(3))
        .flat_map(|(p, q)| {
            let d = (0..3).map(|c| p[c].abs_diff(q[c])).max().unwrap_or(0);
            let d = f64::from(d).min(HEAT_FULL as f64);
            let i = STOPS
                .windows(2)
                .position(|w| d <= w[1].0)
                .unwrap_or(STOPS.len() - 2);
            let ((a, ca), (b, cb)) = (STOPS[i], STOPS[i + 1]);
            let t = if b > a { (d - a) / (b - a) } else { 0.0 };
            let t = if d == 0.0 { 0.0 } else { t };
            [0, 1, 2].map(|c| (ca[c] + t * (cb[c] - ca[c])).round() as u8)
        })
        .collect()
}

/// Writes an RGB8 image as a PNG.
pub fn write_png(path: &std::path::Path, w: u32, h: u32, rgb: &[u8]) -> std::io::Result<()> {
    let file = std::fs::File::create(path)?;
    let mut enc = png::Encoder::new(std::io::BufWriter::new(file), w, h);
    enc.set_color(png::ColorType::Rgb);
    enc.set_depth(png::BitDepth::Eight);
    let mut wr = enc.write_header().map_err(std::io::Error::other)?;
    wr.write_image_data(rgb).map_err(std::io::Error::other)?;
    wr.finish().map_err(std::io::Error::other)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn figures_of_a_known_difference() {
        // two pixels: one exact, one off by (3, 0, 1)
        let r = [10, 20, 30, 100, 100, 100];
        let v = [10, 20, 30, 103, 100, 99];
        let f = compare(&v, &r).expect("same size");
        assert_eq!(f.all.max, 3);
        assert!((f.all.mean - 4.0 / 6.0).abs() < 1e-12);
        assert_eq!(f.channels[0].max, 3);
        assert!((f.channels[0].mean - 1.5).abs() < 1e-12);
        assert_eq!(f.channels[1].max, 0);
        assert!(f.channels[1].psnr.is_infinite());
        // mse over all channels: (9 + 1) / 6
        let want = 10.0 * (255.0f64 * 255.0 / (10.0 / 6.0)).log10();
        assert!((f.all.psnr - want).abs() < 1e-9);
        assert!((f.share_over_one - 0.5).abs() < 1e-12);
        assert!(f.channels_differ());
        assert!(compare(&v[..3], &r).is_none());
    }

    #[test]
    fn the_heat_map_is_black_where_exact_and_bright_where_far() {
        let r = [0, 0, 0, 0, 0, 0, 0, 0, 0];
        let v = [0, 0, 0, 1, 0, 0, 200, 0, 0];
        let h = heat_map(&v, &r);
        assert_eq!(&h[0..3], &[0, 0, 0]);
        assert_eq!(&h[3..6], &[40, 40, 200]);
        assert_eq!(&h[6..9], &[255, 255, 200]);
    }
}
