//! Decoding and encoding the project's images from and to bytes (docs/format.md, "Images").
//!
//! No file access here: callers read the bytes and write the results. Layer PNGs are accepted
//! when their meaning is unambiguous (8- or 16-bit gray, opaque alpha, gray palette or RGB with
//! equal channels); anything else is refused with a reason. Every image is decoded as viewed:
//! its EXIF orientation (JPEG, PNG `eXIf`, TIFF, WebP) is applied before anything else.

use std::io::Cursor;

use image::{DynamicImage, ImageDecoder, ImageFormat, ImageReader, Limits};

use crate::colour::{self, Transfer};
use crate::grid::{GrayGrid, LayerGrid};

/// Largest picture we decode: 100 megapixels (an 8-bit gray copy is 100 MB).
pub const MAX_IMAGE_PIXELS: u64 = 100_000_000;

/// Why an image was refused.
#[derive(Debug, thiserror::Error)]
pub enum ImageIoError {
    /// The bytes are not in an image format we read.
    #[error("{0}: not an image (unrecognised or unsupported format)")]
    NotAnImage(String),
    /// The decoder failed (truncated or corrupt file).
    #[error("{0}: cannot decode image: {1}")]
    Decode(String, String),
    /// Width or height is zero.
    #[error("{0}: the image is empty (0 pixels wide or high)")]
    Empty(String),
    /// Too many pixels to hold.
    #[error("{0}: {1}×{2} pixels is more than the {MAX_IMAGE_PIXELS} this program decodes")]
    TooLarge(String, u32, u32),
    /// A layer image of the wrong size.
    #[error(
        "{what}: layer image is {got_w}×{got_h} pixels, the scene's layer has {want_w}×{want_h} cells"
    )]
    WrongSize {
        what: String,
        got_w: u32,
        got_h: u32,
        want_w: usize,
        want_h: usize,
    },
    /// A layer image whose pixels do not say blocker or portal unambiguously.
    #[error("{0}: {1}")]
    Ambiguous(String, String),
    /// An importance mask of another shape than the target.
    #[error("{0}")]
    Aspect(String),
}

fn decode(bytes: &[u8], what: &str) -> Result<DynamicImage, ImageIoError> {
    let reader = ImageReader::new(Cursor::new(bytes))
        .with_guessed_format()
        .map_err(|e| ImageIoError::Decode(what.into(), e.to_string()))?;
    if reader.format().is_none() {
        return Err(ImageIoError::NotAnImage(what.into()));
    }
    let (w, h) = ImageReader::new(Cursor::new(bytes))
        .with_guessed_format()
        .map_err(|e| ImageIoError::Decode(what.into(), e.to_string()))?
        .into_dimensions()
        .map_err(|e| ImageIoError::Decode(what.into(), e.to_string()))?;
    if w == 0 || h == 0 {
        return Err(ImageIoError::Empty(what.into()));
    }
    if w as u64 * h as u64 > MAX_IMAGE_PIXELS {
        return Err(ImageIoError::TooLarge(what.into(), w, h));
    }
    let mut reader = reader;
    let mut limits = Limits::default();
    limits.max_alloc = Some(2 << 30);
    reader.limits(limits.clone());
    let fail = |e: image::ImageError| ImageIoError::Decode(what.into(), e.to_string());
    let mut decoder = reader.into_decoder().map_err(fail)?;
    limits.reserve(decoder.total_bytes()).map_err(fail)?;
    // Pictures are used as viewed, not as stored: a phone's portrait JPEG says "rotate 90°" in
    // its EXIF orientation (issue 15). An unreadable orientation counts as none.
    let orientation = decoder
        .orientation()
        .unwrap_or(image::metadata::Orientation::NoTransforms);
    let mut img = DynamicImage::from_decoder(decoder).map_err(fail)?;
    img.apply_orientation(orientation);
    Ok(img)
}

/// Decode a layer image of `cells = [cols, rows]`: black (< 128 of 255) is a blocker.
pub fn decode_layer(
    bytes: &[u8],
    cells: [usize; 2],
    what: &str,
) -> Result<LayerGrid, ImageIoError> {
    let levels = decode_levels(bytes, cells, what)?;
    Ok(LayerGrid {
        cols: cells[0],
        rows: cells[1],
        blocker: levels.iter().map(|&v| v < 0x8000).collect(),
    })
}

/// Decode a gray layer image of `cells = [cols, rows]`: each pixel's 8-bit level (16-bit
/// images rounded to the nearest), 0 the medium's darkest, 255 clear.
pub fn decode_gray_layer(
    bytes: &[u8],
    cells: [usize; 2],
    what: &str,
) -> Result<GrayGrid, ImageIoError> {
    let levels = decode_levels(bytes, cells, what)?;
    Ok(GrayGrid {
        cols: cells[0],
        rows: cells[1],
        level: levels
            .iter()
            .map(|&v| ((v as u32 + 128) / 257) as u8)
            .collect(),
    })
}

/// The 16-bit gray values of an opaque gray layer image of exactly `cells` pixels.
fn decode_levels(bytes: &[u8], cells: [usize; 2], what: &str) -> Result<Vec<u16>, ImageIoError> {
    let img = decode(bytes, what)?;
    let (w, h) = (img.width(), img.height());
    if [w as usize, h as usize] != cells {
        return Err(ImageIoError::WrongSize {
            what: what.into(),
            got_w: w,
            got_h: h,
            want_w: cells[0],
            want_h: cells[1],
        });
    }
    let has_alpha = img.color().has_alpha();
    let rgba = img.to_rgba16();
    let mut out = Vec::with_capacity(cells[0] * cells[1]);
    for (n, p) in rgba.pixels().enumerate() {
        let [r, g, b, a] = p.0;
        if has_alpha && a != u16::MAX {
            return Err(ImageIoError::Ambiguous(
                what.into(),
                format!(
                    "pixel ({}, {}) is transparent; a layer image must be opaque",
                    n % cells[0],
                    n / cells[0]
                ),
            ));
        }
        if r != g || g != b {
            return Err(ImageIoError::Ambiguous(
                what.into(),
                format!(
                    "pixel ({}, {}) is coloured; a layer image must be gray",
                    n % cells[0],
                    n / cells[0]
                ),
            ));
        }
        out.push(r);
    }
    Ok(out)
}

/// Encode an 8-bit gray PNG.
pub fn encode_gray_png(width: usize, height: usize, pixels: &[u8]) -> Vec<u8> {
    assert_eq!(pixels.len(), width * height);
    let img = image::GrayImage::from_raw(width as u32, height as u32, pixels.to_vec())
        .expect("buffer size matches");
    let mut out = Vec::new();
    img.write_to(&mut Cursor::new(&mut out), ImageFormat::Png)
        .expect("encoding into memory cannot fail");
    out
}

/// Encode a layer as its PNG (blocker black, portal white).
pub fn encode_layer(grid: &LayerGrid) -> Vec<u8> {
    encode_gray_png(grid.cols, grid.rows, &grid.to_gray8())
}

/// Encode a gray layer as its PNG: one 8-bit gray pixel per cell, its level.
pub fn encode_gray_layer(grid: &GrayGrid) -> Vec<u8> {
    encode_gray_png(grid.cols, grid.rows, &grid.level)
}

/// Decode an 8-bit (or deeper) image into gray values in [0, 1] with its size, for design
/// targets that are already at screen resolution.
pub fn decode_gray(bytes: &[u8], what: &str) -> Result<(usize, usize, Vec<f64>), ImageIoError> {
    let img = decode(bytes, what)?;
    refuse_transparent(&img, what)?;
    let g = img.to_luma16();
    let v = g.pixels().map(|p| p.0[0] as f64 / 65535.0).collect();
    Ok((g.width() as usize, g.height() as usize, v))
}

fn refuse_transparent(img: &DynamicImage, what: &str) -> Result<(), ImageIoError> {
    // On the decoded buffer itself: a converted copy of a large picture would cost 8 bytes a
    // pixel just to look at one channel.
    let opaque = match img {
        DynamicImage::ImageLumaA8(b) => b.pixels().all(|p| p.0[1] == u8::MAX),
        DynamicImage::ImageLumaA16(b) => b.pixels().all(|p| p.0[1] == u16::MAX),
        DynamicImage::ImageRgba8(b) => b.pixels().all(|p| p.0[3] == u8::MAX),
        DynamicImage::ImageRgba16(b) => b.pixels().all(|p| p.0[3] == u16::MAX),
        // (As the 16-bit copy rounded it: an alpha within half a 16-bit step of 1 is opaque.)
        DynamicImage::ImageRgba32F(b) => b.pixels().all(|p| p.0[3] >= 1.0 - 0.5 / 65535.0),
        other => {
            !other.color().has_alpha() || other.to_rgba16().pixels().all(|p| p.0[3] == u16::MAX)
        }
    };
    if !opaque {
        return Err(ImageIoError::Ambiguous(
            what.into(),
            "the image has transparent pixels, which have no brightness; flatten it first".into(),
        ));
    }
    Ok(())
}

/// Aspect ratio (width / height) of an image as viewed (after its EXIF orientation).
pub fn aspect_of(bytes: &[u8], what: &str) -> Result<f64, ImageIoError> {
    let img = decode(bytes, what)?;
    Ok(img.width() as f64 / img.height() as f64)
}

/// Load a target picture as docs/format.md says: each channel decoded to linear light with
/// `transfer` (`Transfer::Srgb` for pictures as cameras and editors write them,
/// `Transfer::Gamma(1.0)` to take the values as linear), the luminance of those
/// ([`colour::luminance`], not a luma of encoded values), scaled in linear light to cover a
/// screen of aspect `aspect` (= width/height in mm), centre-cropped, resampled to `pixels`.
/// Returns linear light in [0, 1], quantised to 8 bits *in the encoded space*
/// ([`quantise`]) so that `target.png`, stored encoded ([`encode_target_png`]), is exactly
/// what was optimised for.
pub fn load_picture(
    bytes: &[u8],
    pixels: [usize; 2],
    aspect: f64,
    transfer: Transfer,
    what: &str,
) -> Result<Vec<f64>, ImageIoError> {
    let img = decode(bytes, what)?;
    refuse_transparent(&img, what)?;
    // Converted a strip of rows at a time: a whole RGB f32 copy is 12 bytes a pixel, 1.2 GB
    // beside the 0.4 GB of luminance for a 100-megapixel picture (a 105 KB PNG of 81 MP peaked
    // at 1.7 GB that way). The values are the same, pixel for pixel.
    const STRIP: u32 = 256;
    let mut linear =
        image::ImageBuffer::<image::Luma<f32>, Vec<f32>>::new(img.width(), img.height());
    for y0 in (0..img.height()).step_by(STRIP as usize) {
        let strip = img
            .crop_imm(0, y0, img.width(), STRIP.min(img.height() - y0))
            .to_rgb32f();
        for (x, y, p) in strip.enumerate_pixels() {
            let p = p.0.map(|c| transfer.decode(c as f64));
            linear.put_pixel(x, y0 + y, image::Luma([colour::luminance(p) as f32]));
        }
    }
    drop(img);
    let (w, h) = (linear.width() as f64, linear.height() as f64);
    // Largest centred crop with the screen's aspect.
    let (cw, ch) = if w / h > aspect {
        (h * aspect, h)
    } else {
        (w, w / aspect)
    };
    let (cw, ch) = (cw.round().max(1.0) as u32, ch.round().max(1.0) as u32);
    let x0 = (
        (w as u32 - cw.min(w as u32)) / 2,
        (h as u32 - ch.min(h as u32)) / 2,
    );
    // A view, not a copy (another 4 bytes a pixel).
    let cropped =
        image::imageops::crop_imm(&linear, x0.0, x0.1, cw.min(w as u32), ch.min(h as u32));
    // Resampled in linear light: a pixel's value is the light its area would cast.
    let resized = image::imageops::resize(
        &*cropped,
        pixels[0] as u32,
        pixels[1] as u32,
        image::imageops::FilterType::Triangle,
    );
    Ok(resized
        .pixels()
        .map(|p| quantise(transfer, p.0[0] as f64))
        .collect())
}

/// Load a colour target like [`load_picture`] (crop to the screen's aspect, resample to
/// `pixels`), keeping the three channels: 8-bit encoded values quantised first (so the saved
/// target PNG is exactly what was optimised for), then decoded to linear light by `transfer`.
/// Returns the encoded 8-bit RGB (for the target PNG) and the linear values.
pub fn load_picture_rgb(
    bytes: &[u8],
    pixels: [usize; 2],
    aspect: f64,
    transfer: crate::colour::Transfer,
    what: &str,
) -> Result<RgbPicture, ImageIoError> {
    let img = decode(bytes, what)?;
    refuse_transparent(&img, what)?;
    let rgb = img.to_rgb32f();
    let (w, h) = (rgb.width() as f64, rgb.height() as f64);
    let (cw, ch) = if w / h > aspect {
        (h * aspect, h)
    } else {
        (w, w / aspect)
    };
    let (cw, ch) = (
        (cw.round().max(1.0) as u32).min(w as u32),
        (ch.round().max(1.0) as u32).min(h as u32),
    );
    let (x0, y0) = ((w as u32 - cw) / 2, (h as u32 - ch) / 2);
    let cropped = image::imageops::crop_imm(&rgb, x0, y0, cw, ch).to_image();
    let resized = image::imageops::resize(
        &cropped,
        pixels[0] as u32,
        pixels[1] as u32,
        image::imageops::FilterType::Triangle,
    );
    let encoded: Vec<[u8; 3]> = resized
        .pixels()
        .map(|p| {
            p.0.map(|v| ((v as f64).clamp(0.0, 1.0) * 255.0).round() as u8)
        })
        .collect();
    let linear = encoded
        .iter()
        .map(|p| p.map(|v| transfer.decode(v as f64 / 255.0)))
        .collect();
    Ok(RgbPicture { encoded, linear })
}

/// A colour picture at screen resolution, one entry per pixel, row-major.
#[derive(Debug, Clone, PartialEq)]
pub struct RgbPicture {
    /// The 8-bit encoded values.
    pub encoded: Vec<[u8; 3]>,
    /// The same decoded to linear light.
    pub linear: Vec<[f64; 3]>,
}

/// Decode an image at screen resolution as 8-bit RGB (a design's colour target).
pub fn decode_rgb8(bytes: &[u8], what: &str) -> Result<(usize, usize, Vec<[u8; 3]>), ImageIoError> {
    let img = decode(bytes, what)?;
    refuse_transparent(&img, what)?;
    let rgb = img.to_rgb8();
    let v = rgb.pixels().map(|p| p.0).collect();
    Ok((rgb.width() as usize, rgb.height() as usize, v))
}

/// Encode an 8-bit RGB PNG.
pub fn encode_rgb_png(width: usize, height: usize, pixels: &[[u8; 3]]) -> Vec<u8> {
    assert_eq!(pixels.len(), width * height);
    let raw = pixels.iter().flatten().copied().collect();
    let img =
        image::RgbImage::from_raw(width as u32, height as u32, raw).expect("buffer size matches");
    let mut out = Vec::new();
    img.write_to(&mut Cursor::new(&mut out), ImageFormat::Png)
        .expect("encoding into memory cannot fail");
    out
}

/// The 8-bit level (0..=255) that stores linear light `v` encoded with `transfer`.
pub fn level_of(transfer: Transfer, v: f64) -> u8 {
    (transfer.encode(v) * 255.0).round().clamp(0.0, 255.0) as u8
}

/// Linear light `v` rounded to the nearest 8-bit level of its `transfer` encoding, so that
/// storing it with [`level_of`] and reading it back ([`decode_target`]) gives it again.
pub fn quantise(transfer: Transfer, v: f64) -> f64 {
    transfer.decode(level_of(transfer, v) as f64 / 255.0)
}

/// How a gray PNG's values are tagged for viewers.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum PngTag {
    /// No colour chunk: cell states and other values that are not light (layers).
    None,
    /// Values encoded with this transfer: `sRGB` (with its `gAMA`) for [`Transfer::Srgb`],
    /// `gAMA` = 1/γ for [`Transfer::Gamma`] (1/1 for linear values).
    Light(Transfer),
}

/// Encode an 8-bit gray PNG tagged with `tag`.
pub fn encode_gray_png_tagged(width: usize, height: usize, pixels: &[u8], tag: PngTag) -> Vec<u8> {
    assert_eq!(pixels.len(), width * height);
    let mut out = Vec::new();
    let mut encoder = png::Encoder::new(&mut out, width as u32, height as u32);
    encoder.set_color(png::ColorType::Grayscale);
    encoder.set_depth(png::BitDepth::Eight);
    match tag {
        PngTag::None => {}
        PngTag::Light(Transfer::Srgb) => {
            encoder.set_source_srgb(png::SrgbRenderingIntent::Perceptual);
            // The gAMA a reader that knows no sRGB chunk should use (PNG spec, 11.3.3.5).
            encoder.set_source_gamma(png::ScaledFloat::from_scaled(45_455));
        }
        PngTag::Light(Transfer::Gamma(g)) => {
            // gAMA stores the file gamma 1/γ in units of 1/100000, rounded.
            let scaled = (100_000.0 / g).round().clamp(1.0, u32::MAX as f64) as u32;
            encoder.set_source_gamma(png::ScaledFloat::from_scaled(scaled));
        }
    }
    let mut writer = encoder.write_header().expect("valid PNG header");
    writer
        .write_image_data(pixels)
        .expect("encoding into memory cannot fail");
    writer.finish().expect("encoding into memory cannot fail");
    out
}

/// Encode linear light (a shadow, physical irradiance in [0, 1]) as what an eye or a camera
/// sees: sRGB-encoded 8-bit gray, tagged `sRGB`.
pub fn encode_light_png(width: usize, height: usize, linear: &[f64]) -> Vec<u8> {
    encode_gray_png_tagged(
        width,
        height,
        &light_levels(linear),
        PngTag::Light(Transfer::Srgb),
    )
}

/// The 8-bit levels of linear light as a shadow PNG stores them: `round(255 · srgb(v))`.
pub fn light_levels(linear: &[f64]) -> Vec<u8> {
    linear
        .iter()
        .map(|&v| level_of(Transfer::Srgb, v))
        .collect()
}

/// Encode a target (linear light) as `target.png`: its 8-bit levels in `transfer`'s encoding,
/// tagged with it.
pub fn encode_target_png(
    width: usize,
    height: usize,
    target: &[f64],
    transfer: Transfer,
) -> Vec<u8> {
    let levels: Vec<u8> = target.iter().map(|&v| level_of(transfer, v)).collect();
    encode_gray_png_tagged(width, height, &levels, PngTag::Light(transfer))
}

/// Decode a stored target (`target.png` of a design) whose values are encoded with
/// `transfer`: its size and linear light per pixel, on the 8-bit levels it was stored at.
pub fn decode_target(
    bytes: &[u8],
    transfer: Transfer,
    what: &str,
) -> Result<(usize, usize, Vec<f64>), ImageIoError> {
    let (w, h, v) = decode_gray(bytes, what)?;
    let v = v
        .into_iter()
        .map(|x| transfer.decode((x * 255.0).round() / 255.0))
        .collect();
    Ok((w, h, v))
}

/// Load an importance mask like a target, refusing one whose aspect ratio differs from the
/// target picture's by more than 1 %.
pub fn load_mask(
    bytes: &[u8],
    target_aspect: f64,
    pixels: [usize; 2],
    screen_aspect: f64,
    what: &str,
) -> Result<Vec<f64>, ImageIoError> {
    let a = aspect_of(bytes, what)?;
    if (a / target_aspect - 1.0).abs() > 0.01 {
        return Err(ImageIoError::Aspect(format!(
            "{what}: mask aspect ratio {a:.4} differs from the target's {target_aspect:.4}"
        )));
    }
    // A mask is an importance painted by eye, not light: its values are used as stored.
    load_picture(bytes, pixels, screen_aspect, Transfer::Gamma(1.0), what)
}

#[cfg(test)]
mod tests;
