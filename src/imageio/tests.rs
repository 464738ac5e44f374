use super::*;

#[test]
fn transparency_is_read_from_every_kind_of_alpha_channel() {
    use image::{ImageBuffer, LumaA, Rgb, Rgba};
    let opaque = [
        DynamicImage::ImageLumaA8(ImageBuffer::from_pixel(3, 2, LumaA([9, 255]))),
        DynamicImage::ImageLumaA16(ImageBuffer::from_pixel(3, 2, LumaA([9, u16::MAX]))),
        DynamicImage::ImageRgba8(ImageBuffer::from_pixel(3, 2, Rgba([1, 2, 3, 255]))),
        DynamicImage::ImageRgba16(ImageBuffer::from_pixel(3, 2, Rgba([1, 2, 3, u16::MAX]))),
        DynamicImage::ImageRgba32F(ImageBuffer::from_pixel(3, 2, Rgba([0.5, 0.5, 0.5, 1.0]))),
        DynamicImage::ImageRgb8(ImageBuffer::from_pixel(3, 2, Rgb([1, 2, 3]))),
    ];
    for img in opaque {
        assert!(refuse_transparent(&img, "t").is_ok(), "{:?}", img.color());
        // One pixel a little transparent is refused, whatever the channel's type.
        let mut rgba = img.to_rgba32f();
        if img.color().has_alpha() {
            rgba.get_pixel_mut(2, 1).0[3] = 0.5;
            let back = match img {
                DynamicImage::ImageLumaA8(_) => {
                    DynamicImage::ImageLumaA8(DynamicImage::ImageRgba32F(rgba).to_luma_alpha8())
                }
                DynamicImage::ImageLumaA16(_) => {
                    DynamicImage::ImageLumaA16(DynamicImage::ImageRgba32F(rgba).to_luma_alpha16())
                }
                DynamicImage::ImageRgba8(_) => {
                    DynamicImage::ImageRgba8(DynamicImage::ImageRgba32F(rgba).to_rgba8())
                }
                DynamicImage::ImageRgba16(_) => {
                    DynamicImage::ImageRgba16(DynamicImage::ImageRgba32F(rgba).to_rgba16())
                }
                _ => DynamicImage::ImageRgba32F(rgba),
            };
            let e = refuse_transparent(&back, "t").unwrap_err().to_string();
            assert!(e.contains("transparent"), "{e}");
        }
    }
}

#[test]
fn layer_round_trip() {
    let mut g = LayerGrid::open(5, 3);
    g.set(1, 2, true);
    g.set(4, 0, true);
    let back = decode_layer(&encode_layer(&g), [5, 3], "t").unwrap();
    assert_eq!(back, g);
}

#[test]
fn wrong_size_is_refused() {
    let g = LayerGrid::open(5, 3);
    let e = decode_layer(&encode_layer(&g), [3, 5], "t")
        .unwrap_err()
        .to_string();
    assert!(e.contains("5×3"), "{e}");
}

/// A `w`×`h` JPEG, left half black and right half white as stored, whose EXIF orientation
/// is `orientation` (6 = rotate 90° clockwise to view, a phone's portrait).
pub(crate) fn jpeg_with_orientation(w: u32, h: u32, orientation: u16) -> Vec<u8> {
    let img =
        image::GrayImage::from_fn(w, h, |x, _| image::Luma([if x < w / 2 { 0 } else { 255 }]));
    let mut jpeg = Vec::new();
    img.write_to(&mut Cursor::new(&mut jpeg), ImageFormat::Jpeg)
        .unwrap();
    // APP1 "Exif": a big-endian TIFF header and one IFD entry, Orientation (0x0112, SHORT).
    let mut tiff = b"MM\0\x2a\0\0\0\x08\0\x01\x01\x12\0\x03\0\0\0\x01".to_vec();
    tiff.extend(orientation.to_be_bytes());
    tiff.extend([0, 0, 0, 0, 0, 0]);
    let mut app1 = b"Exif\0\0".to_vec();
    app1.extend(tiff);
    let mut out = jpeg[..2].to_vec();
    out.extend([0xff, 0xe1]);
    out.extend(((app1.len() + 2) as u16).to_be_bytes());
    out.extend(app1);
    out.extend(&jpeg[2..]);
    out
}

#[test]
fn exif_orientation_is_applied() {
    let bytes = jpeg_with_orientation(64, 32, 6);
    assert!(
        (aspect_of(&bytes, "t").unwrap() - 0.5).abs() < 1e-9,
        "viewed as portrait"
    );
    // Rotated 90° clockwise the stored left (black) half is on top.
    let v = load_picture(&bytes, [8, 16], 0.5, Transfer::Gamma(1.0), "t").unwrap();
    let top: f64 = v[..8 * 4].iter().sum::<f64>() / 32.0;
    let bottom: f64 = v[8 * 12..].iter().sum::<f64>() / 32.0;
    assert!(top < 0.1 && bottom > 0.9, "top {top} bottom {bottom}");
    let plain = jpeg_with_orientation(64, 32, 1);
    assert!((aspect_of(&plain, "t").unwrap() - 2.0).abs() < 1e-9);
}

/// A 2×1 RGB PNG of these two pixels.
fn rgb_png(p: [[u8; 3]; 2]) -> Vec<u8> {
    let img = image::RgbImage::from_fn(2, 1, |x, _| image::Rgb(p[x as usize]));
    let mut out = Vec::new();
    img.write_to(&mut Cursor::new(&mut out), ImageFormat::Png)
        .unwrap();
    out
}

#[test]
fn load_picture_decodes_each_channel_then_takes_the_luminance() {
    let gray = encode_gray_png(2, 1, &[128, 128]);
    let v = load_picture(&gray, [2, 1], 2.0, Transfer::Srgb, "t").unwrap();
    // sRGB 128 is about 21.6 % light, on its 8-bit level.
    assert!(
        (v[0] - colour::srgb_to_linear(128.0 / 255.0)).abs() < 1e-12,
        "{v:?}"
    );
    let v = load_picture(&gray, [2, 1], 2.0, Transfer::Gamma(1.0), "t").unwrap();
    assert_eq!(v[0], 128.0 / 255.0, "gamma 1: the value as stored");
    let v = load_picture(&gray, [2, 1], 2.0, Transfer::Gamma(2.2), "t").unwrap();
    assert!((v[0] - (128.0f64 / 255.0).powf(2.2)).abs() < 1e-12, "{v:?}");
    // Pure red: luminance of the decoded channels (0.2126), not a luma of encoded values;
    // half-level red: 0.2126 × decode(128) (a luma of encoded values would give 0.107).
    let red = rgb_png([[255, 0, 0], [128, 0, 0]]);
    let v = load_picture(&red, [2, 1], 2.0, Transfer::Srgb, "t").unwrap();
    let want = |y: f64| quantise(Transfer::Srgb, y);
    assert!((v[0] - want(0.2126)).abs() < 1e-12, "{v:?}");
    let half = 0.2126 * colour::srgb_to_linear(128.0 / 255.0);
    assert!((v[1] - want(half)).abs() < 1e-12 && v[1] < 0.05, "{v:?}");
}

#[test]
fn an_encoded_target_round_trips_exactly() {
    let linear: Vec<f64> = (0..256).map(|i| (i as f64 / 255.0).powi(3)).collect();
    for t in [Transfer::Srgb, Transfer::Gamma(1.0), Transfer::Gamma(2.2)] {
        let target: Vec<f64> = linear.iter().map(|&v| quantise(t, v)).collect();
        let png = encode_target_png(16, 16, &target, t);
        let (w, h, back) = decode_target(&png, t, "t").unwrap();
        assert_eq!((w, h), (16, 16));
        assert_eq!(back, target, "{t:?}");
        for (&q, &v) in target.iter().zip(&linear) {
            assert_eq!(quantise(t, q), q, "{t:?}: quantising is idempotent");
            assert!((t.encode(q) - t.encode(v)).abs() <= 0.5 / 255.0 + 1e-12);
        }
    }
}

#[test]
fn light_pngs_carry_the_srgb_chunk_and_layers_none() {
    let find = |bytes: &[u8]| {
        let r = png::Decoder::new(Cursor::new(bytes.to_vec()))
            .read_info()
            .unwrap();
        let info = r.info();
        (
            info.srgb.is_some(),
            info.gama_chunk.map(|g| g.into_scaled()),
        )
    };
    assert_eq!(
        find(&encode_light_png(2, 1, &[0.0, 0.5])),
        (true, Some(45_455))
    );
    let t = encode_target_png(2, 1, &[0.0, 0.5], Transfer::Gamma(2.2));
    assert_eq!(find(&t), (false, Some(45_455)));
    let t = encode_target_png(2, 1, &[0.0, 0.5], Transfer::Gamma(1.0));
    assert_eq!(find(&t), (false, Some(100_000)));
    assert_eq!(find(&encode_layer(&LayerGrid::open(2, 1))), (false, None));
    // The light PNG stores the sRGB levels: 0.5 linear is level 188.
    let (_, _, v) = decode_gray(&encode_light_png(2, 1, &[0.0, 0.5]), "t").unwrap();
    assert_eq!((v[1] * 255.0).round(), 188.0);
}

#[test]
fn garbage_is_not_an_image() {
    assert!(matches!(
        decode_layer(b"hello world", [1, 1], "t"),
        Err(ImageIoError::NotAnImage(_))
    ));
}
