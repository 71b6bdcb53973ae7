//! Encoded image bytes → the RGB pixels transformers' `load_image` gives (spec §1.2): Pillow's decoder, then
//! `ImageOps.exif_transpose` (the EXIF orientation tag is applied, so the model sees, and coordinates refer
//! to, the upright image a viewer shows), then `convert("RGB")`.
//!
//! JPEG is decoded by libjpeg-turbo, the library inside Pillow, with Pillow's settings (accurate integer
//! IDCT, fancy upsampling, block smoothing; 4-channel files read as Adobe-inverted CMYK and converted with
//! Pillow's `cmyk2rgb`), so the pixels are identical to the reference rather than close. PNG and WebP go
//! through the `image` crate, whose output for them is already identical.

use super::{to_rgb, RgbImage};
use crate::error::{Error, Result};
use image::metadata::Orientation;
use image::{DynamicImage, ImageDecoder, ImageFormat};

/// An image whose header has been read and whose size is within the limit.
struct Opened<'a> {
    source: Source<'a>,
    width: usize,
    height: usize,
    orientation: Orientation,
}

enum Source<'a> {
    Jpeg(jpeg::Header),
    Other(Box<dyn ImageDecoder + 'a>),
}

/// Reads the header of PNG, JPEG or WebP bytes and refuses images above `max_pixels` before any pixel is
/// decoded.
fn open(bytes: &[u8], max_pixels: u64) -> Result<Opened<'_>> {
    let format = image::guess_format(bytes).map_err(|_| {
        Error::Image("unrecognised image format: send a PNG, JPEG or WebP file".into())
    })?;
    let opened = match format {
        ImageFormat::Jpeg => {
            let header = jpeg::header(bytes)?;
            Opened {
                width: header.width,
                height: header.height,
                orientation: header.orientation,
                source: Source::Jpeg(header),
            }
        }
        _ => {
            let mut decoder = other::decoder(bytes, format, max_pixels)?;
            let (w, h) = decoder.dimensions();
            // No (valid) tag: no transpose, as Pillow treats it.
            let orientation = decoder.orientation().unwrap_or(Orientation::NoTransforms);
            Opened {
                width: w as usize,
                height: h as usize,
                orientation,
                source: Source::Other(Box::new(decoder)),
            }
        }
    };
    let (w, h) = (opened.width as u64, opened.height as u64);
    if w * h > max_pixels {
        return Err(Error::Image(format!(
            "image is {w}x{h} = {} pixels, above the limit of {max_pixels}; downscale it first",
            w * h
        )));
    }
    Ok(opened)
}

/// Width and height of the upright image (orientation tag applied) from the header alone, refusing images
/// above `max_pixels` before any pixel is decoded.
pub fn image_size(bytes: &[u8], max_pixels: u64) -> Result<(usize, usize)> {
    let o = open(bytes, max_pixels)?;
    Ok(upright_size(o.width, o.height, o.orientation))
}

/// Decodes PNG, JPEG or WebP bytes into upright RGB exactly as the reference loads them, refusing images
/// above `max_pixels` from their header.
pub fn decode_rgb(bytes: &[u8], max_pixels: u64) -> Result<RgbImage> {
    let o = open(bytes, max_pixels)?;
    let rgb = match o.source {
        Source::Jpeg(header) => jpeg::decode(bytes, &header)?,
        Source::Other(decoder) => {
            let img = DynamicImage::from_decoder(decoder)
                .map_err(|e| Error::Image(format!("cannot decode image: {e}")))?;
            to_rgb(&img)?
        }
    };
    Ok(apply_orientation(rgb, o.orientation))
}

fn swaps_sides(o: Orientation) -> bool {
    matches!(
        o,
        Orientation::Rotate90
            | Orientation::Rotate270
            | Orientation::Rotate90FlipH
            | Orientation::Rotate270FlipH
    )
}

fn upright_size(w: usize, h: usize, o: Orientation) -> (usize, usize) {
    if swaps_sides(o) {
        (h, w)
    } else {
        (w, h)
    }
}

/// `ImageOps.exif_transpose`: the same eight EXIF orientations, as the `image` crate defines them.
fn apply_orientation(rgb: RgbImage, o: Orientation) -> RgbImage {
    if o == Orientation::NoTransforms {
        return rgb;
    }
    let RgbImage {
        width,
        height,
        data,
    } = rgb;
    let buf = image::RgbImage::from_raw(width as u32, height as u32, data)
        .expect("an RgbImage holds width·height·3 bytes");
    let mut img = DynamicImage::ImageRgb8(buf);
    img.apply_orientation(o);
    let (w, h) = (img.width() as usize, img.height() as usize);
    RgbImage {
        width: w,
        height: h,
        data: img.into_rgb8().into_raw(),
    }
}

/// PNG and WebP through the `image` crate.
mod other {
    use super::*;

    pub(super) fn decoder(
        bytes: &[u8],
        format: ImageFormat,
        max_pixels: u64,
    ) -> Result<impl ImageDecoder + '_> {
        let mut reader = image::ImageReader::with_format(std::io::Cursor::new(bytes), format);
        let mut limits = image::Limits::default();
        limits.max_alloc = Some(max_pixels.saturating_mul(16).max(1 << 20));
        reader.limits(limits);
        reader
            .into_decoder()
            .map_err(|e| Error::Image(format!("cannot read image header: {e}")))
    }
}

/// JPEG through libjpeg-turbo's decoder (the libjpeg API of MozJPEG, a libjpeg-turbo fork whose decoder is
/// libjpeg-turbo's, built from source by the `mozjpeg-sys` crate with only a C compiler; its SIMD code is
/// added where `nasm` is installed, with output bit-identical to the C code). The library's defaults are
/// Pillow's decoding settings; they are set explicitly anyway.
mod jpeg {
    use super::*;
    use mozjpeg::{ColorSpace, DctMethod, Decompress};
    use mozjpeg_sys::{jpeg_common_struct, jpeg_error_mgr};
    use std::ffi::c_int;

    pub(super) struct Header {
        pub width: usize,
        pub height: usize,
        pub orientation: Orientation,
        /// Four components (CMYK or YCCK): Pillow reads them as Adobe-inverted CMYK.
        pub cmyk: bool,
    }

    pub(super) fn header(bytes: &[u8]) -> Result<Header> {
        let (width, height, cmyk) = guarded("cannot read JPEG header", || {
            let d = open(bytes)?;
            let cmyk = matches!(d.color_space(), ColorSpace::JCS_CMYK | ColorSpace::JCS_YCCK);
            Ok((d.width(), d.height(), cmyk))
        })?;
        Ok(Header {
            width,
            height,
            orientation: exif_orientation(bytes),
            cmyk,
        })
    }

    pub(super) fn decode(bytes: &[u8], header: &Header) -> Result<RgbImage> {
        let (width, height) = (header.width, header.height);
        let out = if header.cmyk {
            ColorSpace::JCS_CMYK
        } else {
            // Grey files come out replicated, as Pillow's L → RGB conversion does.
            ColorSpace::JCS_RGB
        };
        let pixels: Vec<u8> = guarded("cannot decode JPEG", || {
            let mut d = open(bytes)?;
            d.dct_method(DctMethod::IntegerSlow);
            d.do_fancy_upsampling(true);
            d.do_block_smoothing(true);
            let mut started = d.to_colorspace(out)?;
            let pixels = started.read_scanlines::<u8>()?;
            started.finish()?;
            Ok(pixels)
        })?;
        let channels = if header.cmyk { 4 } else { 3 };
        if pixels.len() != width * height * channels {
            return Err(Error::Image(format!(
                "cannot decode JPEG: {} bytes of pixels for a {width}x{height} image",
                pixels.len()
            )));
        }
        let data = if header.cmyk {
            pixels
                .chunks_exact(4)
                .flat_map(|p| cmyk_inverted_to_rgb([p[0], p[1], p[2], p[3]]))
                .collect()
        } else {
            pixels
        };
        Ok(RgbImage {
            width,
            height,
            data,
        })
    }

    /// Reads the header with an error manager that turns every libjpeg warning (truncated data, corrupt
    /// segments) into an error, as TurboJPEG and Pillow's "image file is truncated" do.
    fn open(bytes: &[u8]) -> std::io::Result<Decompress<&[u8]>> {
        Decompress::builder().with_err(error_mgr()).from_mem(bytes)
    }

    /// libjpeg reports errors by calling `error_exit`, which must not return: ours unwinds (the library is
    /// built for it, `C-unwind`) with the formatted message, and [`guarded`] catches it.
    fn error_mgr() -> jpeg_error_mgr {
        // SAFETY: a zeroed error manager is what `jpeg_std_error` expects to fill in.
        let mut err: jpeg_error_mgr = unsafe { std::mem::zeroed() };
        unsafe { mozjpeg_sys::jpeg_std_error(&mut err) };
        err.error_exit = Some(fail);
        err.emit_message = Some(warn_is_fail);
        err
    }

    unsafe extern "C-unwind" fn fail(cinfo: &mut jpeg_common_struct) {
        let mut buf = [0u8; 80];
        // SAFETY: `err` points at the manager `error_mgr` made; `format_message` writes at most 80 bytes
        // (JMSG_LENGTH_MAX), NUL-terminated. Its binding takes `&[u8; 80]`, but it writes: call it through a
        // pointer type that says so.
        let msg = unsafe {
            let err = &*cinfo.err;
            match err.format_message {
                Some(f) => {
                    type Format = unsafe extern "C-unwind" fn(*mut jpeg_common_struct, *mut u8);
                    let f: Format = std::mem::transmute(f);
                    f(cinfo, buf.as_mut_ptr());
                    let n = buf.iter().position(|&b| b == 0).unwrap_or(buf.len());
                    String::from_utf8_lossy(&buf[..n]).into_owned()
                }
                None => format!("libjpeg error {}", err.msg_code),
            }
        };
        std::panic::resume_unwind(Box::new(msg));
    }

    /// Level −1 is a warning (corrupt or truncated data, which libjpeg would paper over with grey); higher
    /// levels are trace messages.
    unsafe extern "C-unwind" fn warn_is_fail(cinfo: &mut jpeg_common_struct, level: c_int) {
        if level < 0 {
            unsafe { fail(cinfo) }
        }
    }

    /// Runs `f`, turning both its `io::Error` and a libjpeg error (an unwind from [`fail`]) into
    /// [`Error::Image`] prefixed by `what`.
    fn guarded<T>(what: &str, f: impl FnOnce() -> std::io::Result<T>) -> Result<T> {
        match std::panic::catch_unwind(std::panic::AssertUnwindSafe(f)) {
            Ok(Ok(v)) => Ok(v),
            Ok(Err(e)) => Err(Error::Image(format!("{what}: {e}"))),
            Err(payload) => {
                let msg = payload
                    .downcast_ref::<String>()
                    .cloned()
                    .or_else(|| payload.downcast_ref::<&str>().map(|s| s.to_string()))
                    .unwrap_or_else(|| "libjpeg error".into());
                Err(Error::Image(format!("{what}: {msg}")))
            }
        }
    }

    /// Pillow's `CMYK;I` unpacking (each component inverted, the Adobe convention it assumes for every
    /// 4-channel JPEG) followed by `cmyk2rgb` from `Convert.c`, in its integer steps.
    pub(super) fn cmyk_inverted_to_rgb(raw: [u8; 4]) -> [u8; 3] {
        let [c, m, y, k] = raw.map(|v| 255 - v as i32);
        let nk = 255 - k;
        let muldiv255 = |a: i32, b: i32| {
            let t = a * b + 128;
            ((t >> 8) + t) >> 8
        };
        let channel = |v: i32| (nk - muldiv255(v, nk)).clamp(0, 255) as u8;
        [channel(c), channel(m), channel(y)]
    }

    /// The orientation tag of the first APP1 `Exif` segment before the image data, as Pillow's `getexif`
    /// reads it; none when absent or invalid.
    fn exif_orientation(bytes: &[u8]) -> Orientation {
        let mut i = 2; // after SOI
        while i + 4 <= bytes.len() {
            if bytes[i] != 0xFF {
                break;
            }
            let marker = bytes[i + 1];
            if marker == 0xFF {
                i += 1; // fill byte
                continue;
            }
            if marker == 0xDA || marker == 0xD9 {
                break; // start of scan / end of image: no metadata after this
            }
            if (0xD0..=0xD7).contains(&marker) || marker == 0x01 {
                i += 2;
                continue;
            }
            let len = u16::from_be_bytes([bytes[i + 2], bytes[i + 3]]) as usize;
            let Some(segment) = bytes.get(i + 4..i + 2 + len) else {
                break;
            };
            if marker == 0xE1 {
                if let Some(tiff) = segment.strip_prefix(b"Exif\0\0") {
                    return Orientation::from_exif_chunk(tiff).unwrap_or(Orientation::NoTransforms);
                }
            }
            i += 2 + len;
        }
        Orientation::NoTransforms
    }
}

#[cfg(test)]
mod tests {
    use super::jpeg::cmyk_inverted_to_rgb;

    #[test]
    fn cmyk_follows_pillow_integer_steps() {
        // Raw (inverted) samples: 255 = no ink, 0 = full ink.
        assert_eq!(cmyk_inverted_to_rgb([255, 255, 255, 255]), [255, 255, 255]);
        assert_eq!(cmyk_inverted_to_rgb([255, 255, 255, 0]), [0, 0, 0]);
        assert_eq!(cmyk_inverted_to_rgb([0, 255, 255, 255]), [0, 255, 255]);
        // c = 100, k = 50 (inverted 155, 205): nk = 205, 205 - 100·205/255 ≈ 124.6 → Pillow's rounding: 125.
        assert_eq!(cmyk_inverted_to_rgb([155, 255, 255, 205])[0], 125);
    }
}
