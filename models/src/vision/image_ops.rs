//! Pixel work the models need: decoding, letterboxing and affine sampling.

use tutor_engine::perception::{Image, PerceptionError};

pub fn load(path: &std::path::Path) -> Result<Image, PerceptionError> {
    let img = image::open(path)
        .map_err(|e| PerceptionError::bad(path.display(), format!("cannot read the image: {e}")))?
        .to_rgb8();
    let (w, h) = img.dimensions();
    Ok(Image::new(w, h, img.into_raw()))
}

/// An image scaled to fit a square `side`, centred, with black borders; and
/// how to map its coordinates back.
pub struct Letterbox {
    pub rgb: Vec<u8>,
    pub side: u32,
    pub scale: f64,
    pub pad_x: f64,
    pub pad_y: f64,
}

impl Letterbox {
    /// From letterbox pixels to source pixels.
    pub fn to_source(&self, x: f64, y: f64) -> (f64, f64) {
        ((x - self.pad_x) / self.scale, (y - self.pad_y) / self.scale)
    }
}

pub fn letterbox(img: &Image, side: u32) -> Letterbox {
    let scale = side as f64 / img.width.max(img.height) as f64;
    let nw = ((img.width as f64 * scale).round() as u32).clamp(1, side);
    let nh = ((img.height as f64 * scale).round() as u32).clamp(1, side);
    // A view over the frame's pixels: no copy of the whole frame.
    let src =
        image::ImageBuffer::<image::Rgb<u8>, &[u8]>::from_raw(img.width, img.height, &img.rgb[..])
            .expect("sized");
    let small = image::imageops::resize(&src, nw, nh, image::imageops::FilterType::Triangle);
    let (px, py) = ((side - nw) / 2, (side - nh) / 2);
    let mut rgb = vec![0u8; (side * side * 3) as usize];
    for y in 0..nh {
        let d = (((py + y) * side + px) * 3) as usize;
        let s = (y * nw * 3) as usize;
        rgb[d..d + (nw * 3) as usize].copy_from_slice(&small.as_raw()[s..s + (nw * 3) as usize]);
    }
    Letterbox {
        rgb,
        side,
        scale: nw as f64 / img.width as f64,
        pad_x: px as f64,
        pad_y: py as f64,
    }
}

/// A 2-D similarity (rotation, uniform scale, shift): dst = s·R·src + t.
#[derive(Debug, Clone, Copy)]
pub struct Similarity {
    pub a: f64,
    pub b: f64,
    pub tx: f64,
    pub ty: f64,
}

impl Similarity {
    /// Least-squares fit taking `src` points onto `dst` points (Umeyama,
    /// without reflection).
    pub fn fit(src: &[(f64, f64)], dst: &[(f64, f64)]) -> Similarity {
        let n = src.len() as f64;
        let (mx, my) = src
            .iter()
            .fold((0.0, 0.0), |a, p| (a.0 + p.0 / n, a.1 + p.1 / n));
        let (ux, uy) = dst
            .iter()
            .fold((0.0, 0.0), |a, p| (a.0 + p.0 / n, a.1 + p.1 / n));
        let (mut sxx, mut sxy, mut var) = (0.0, 0.0, 0.0);
        for (s, d) in src.iter().zip(dst) {
            let (x, y) = (s.0 - mx, s.1 - my);
            let (u, v) = (d.0 - ux, d.1 - uy);
            sxx += x * u + y * v;
            sxy += x * v - y * u;
            var += x * x + y * y;
        }
        let (a, b) = if var > 0.0 {
            (sxx / var, sxy / var)
        } else {
            (1.0, 0.0)
        };
        Similarity {
            a,
            b,
            tx: ux - (a * mx - b * my),
            ty: uy - (b * mx + a * my),
        }
    }

    pub fn apply(&self, x: f64, y: f64) -> (f64, f64) {
        (
            self.a * x - self.b * y + self.tx,
            self.b * x + self.a * y + self.ty,
        )
    }

    pub fn inverse(&self) -> Similarity {
        let d = self.a * self.a + self.b * self.b;
        let (a, b) = (self.a / d, -self.b / d);
        Similarity {
            a,
            b,
            tx: -(a * self.tx - b * self.ty),
            ty: -(b * self.tx + a * self.ty),
        }
    }

    pub fn scale(&self) -> f64 {
        (self.a * self.a + self.b * self.b).sqrt()
    }
}

fn bilinear(img: &Image, x: f64, y: f64, c: usize) -> f64 {
    let (w, h) = (img.width as i64, img.height as i64);
    let x0 = x.floor() as i64;
    let y0 = y.floor() as i64;
    let (fx, fy) = (x - x0 as f64, y - y0 as f64);
    let px = |xx: i64, yy: i64| -> f64 {
        let xx = xx.clamp(0, w - 1);
        let yy = yy.clamp(0, h - 1);
        img.rgb[((yy * w + xx) * 3) as usize + c] as f64
    };
    let top = px(x0, y0) * (1.0 - fx) + px(x0 + 1, y0) * fx;
    let bot = px(x0, y0 + 1) * (1.0 - fx) + px(x0 + 1, y0 + 1) * fx;
    top * (1.0 - fy) + bot * fy
}

/// Sample a `size`×`size` chip whose pixel (u, v) comes from source point
/// `to_src(u, v)`. When the chip is much smaller than the face, several
/// samples a pixel are averaged so the chip does not alias.
pub fn warp(img: &Image, to_src: &Similarity, size: u32) -> Vec<f32> {
    let n = (to_src.scale().ceil() as usize).clamp(1, 4);
    let mut out = Vec::with_capacity((size * size * 3) as usize);
    for v in 0..size {
        for u in 0..size {
            let mut acc = [0.0f64; 3];
            for sy in 0..n {
                for sx in 0..n {
                    let uu = u as f64 + (sx as f64 + 0.5) / n as f64 - 0.5;
                    let vv = v as f64 + (sy as f64 + 0.5) / n as f64 - 0.5;
                    let (x, y) = to_src.apply(uu, vv);
                    for (c, a) in acc.iter_mut().enumerate() {
                        *a += bilinear(img, x, y, c);
                    }
                }
            }
            let k = (n * n) as f64;
            out.extend(acc.iter().map(|a| (a / k) as f32));
        }
    }
    out
}

/// Variance of the Laplacian of the grey image: the usual blur measure.
pub fn sharpness(rgb: &[f32], size: usize) -> f64 {
    let g: Vec<f64> = rgb
        .chunks(3)
        .map(|p| 0.299 * p[0] as f64 + 0.587 * p[1] as f64 + 0.114 * p[2] as f64)
        .collect();
    let mut vals = Vec::with_capacity(size * size);
    for y in 1..size - 1 {
        for x in 1..size - 1 {
            let c = g[y * size + x];
            let l = g[(y - 1) * size + x]
                + g[(y + 1) * size + x]
                + g[y * size + x - 1]
                + g[y * size + x + 1]
                - 4.0 * c;
            vals.push(l);
        }
    }
    let m = vals.iter().sum::<f64>() / vals.len() as f64;
    vals.iter().map(|v| (v - m) * (v - m)).sum::<f64>() / vals.len() as f64
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn similarity_fits_and_inverts() {
        let t = Similarity {
            a: 0.8,
            b: 0.6,
            tx: 5.0,
            ty: -3.0,
        };
        let src = [(0.0, 0.0), (10.0, 0.0), (5.0, 8.0)];
        let dst: Vec<_> = src.iter().map(|p| t.apply(p.0, p.1)).collect();
        let f = Similarity::fit(&src, &dst);
        assert!((f.a - 0.8).abs() < 1e-9 && (f.b - 0.6).abs() < 1e-9 && (f.tx - 5.0).abs() < 1e-9);
        let (x, y) = f.inverse().apply(dst[2].0, dst[2].1);
        assert!((x - 5.0).abs() < 1e-9 && (y - 8.0).abs() < 1e-9);
    }

    #[test]
    fn letterbox_maps_back() {
        let img = Image::blank(640, 320);
        let lb = letterbox(&img, 256);
        assert_eq!(lb.pad_y, 64.0);
        let (x, y) = lb.to_source(128.0, 128.0);
        assert!((x - 320.0).abs() < 1.0 && (y - 160.0).abs() < 1.0);
    }
}
