//! Screen capture for `gta1 ground --screen` and the MCP tool's `screen: true`: the X11 display `DISPLAY`
//! names, read with the X protocol's GetImage (x11rb, the protocol in pure Rust: no C library), as a PNG in
//! the display's own pixels, so that a point found in it is a point to click.
//!
//! Wayland (without Xwayland), macOS and Windows are not captured: the error says to pass the screenshot.

use x11rb::connection::Connection;
use x11rb::protocol::xproto::{ConnectionExt, ImageFormat, ImageOrder, VisualClass};

/// A captured screen.
pub struct Capture {
    /// The screen as a PNG.
    pub png: Vec<u8>,
    pub width: u32,
    pub height: u32,
}

/// Why the screen could not be captured, with what to do instead.
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct CaptureError(String);

/// What to do when there is nothing to capture.
const PASS_IMAGE: &str = "pass the screenshot as a file instead (the `image` argument, or --image)";

/// Captures the whole root window of the X11 screen `DISPLAY` names.
pub fn capture() -> Result<Capture, CaptureError> {
    let Some(display) = std::env::var_os("DISPLAY").filter(|d| !d.is_empty()) else {
        let why = if std::env::var_os("WAYLAND_DISPLAY").is_some() {
            "this is a Wayland session without X11 (DISPLAY is unset): gta1 captures X11 displays only"
        } else if cfg!(any(target_os = "macos", target_os = "windows")) {
            "gta1 captures X11 displays only, not this system's screen"
        } else {
            "there is no display to capture: DISPLAY is unset"
        };
        return Err(CaptureError(format!("{why}; {PASS_IMAGE}")));
    };
    let display = display.to_string_lossy().into_owned();
    let fail = |what: &str, e: &dyn std::fmt::Display| {
        CaptureError(format!(
            "cannot {what} on the X display {display:?}: {e}; check DISPLAY and that this user may use the \
             display (XAUTHORITY), or {PASS_IMAGE}"
        ))
    };
    let (conn, screen_num) = x11rb::connect(Some(&display)).map_err(|e| fail("connect", &e))?;
    let setup = conn.setup();
    let screen = &setup.roots[screen_num];
    let (w, h) = (screen.width_in_pixels, screen.height_in_pixels);
    let reply = conn
        .get_image(ImageFormat::Z_PIXMAP, screen.root, 0, 0, w, h, !0)
        .map_err(|e| fail("read the screen", &e))?
        .reply()
        .map_err(|e| fail("read the screen", &e))?;
    let visual = screen
        .allowed_depths
        .iter()
        .flat_map(|d| d.visuals.iter())
        .find(|v| v.visual_id == reply.visual)
        .ok_or_else(|| {
            fail(
                "read the screen",
                &"the image's visual is not on the screen",
            )
        })?;
    let format = setup
        .pixmap_formats
        .iter()
        .find(|f| f.depth == reply.depth)
        .ok_or_else(|| {
            fail(
                "read the screen",
                &"no pixmap format for the screen's depth",
            )
        })?;
    if !matches!(
        visual.class,
        VisualClass::TRUE_COLOR | VisualClass::DIRECT_COLOR
    ) || !matches!(format.bits_per_pixel, 24 | 32)
    {
        return Err(fail(
            "read the screen",
            &format!(
                "a {}-bit {:?} display is not supported (24-bit true colour is)",
                format.bits_per_pixel, visual.class
            ),
        ));
    }
    let rgb = to_rgb(
        &reply.data,
        (w as usize, h as usize),
        format.bits_per_pixel as usize,
        format.scanline_pad as usize,
        setup.image_byte_order == ImageOrder::MSB_FIRST,
        [visual.red_mask, visual.green_mask, visual.blue_mask],
    )
    .map_err(|e| fail("read the screen", &e))?;
    let img = image::RgbImage::from_raw(w as u32, h as u32, rgb)
        .ok_or_else(|| fail("read the screen", &"the image has the wrong size"))?;
    let mut png = Vec::new();
    img.write_to(&mut std::io::Cursor::new(&mut png), image::ImageFormat::Png)
        .map_err(|e| fail("encode the screen", &e))?;
    Ok(Capture {
        png,
        width: w as u32,
        height: h as u32,
    })
}

/// Z-pixmap rows (each padded to `pad` bits) of `bpp`-bit pixels in the server's byte order → RGB bytes, the
/// channels taken by the visual's masks.
fn to_rgb(
    data: &[u8],
    (w, h): (usize, usize),
    bpp: usize,
    pad: usize,
    msb_first: bool,
    masks: [u32; 3],
) -> Result<Vec<u8>, String> {
    let bytes = bpp / 8;
    let stride = (w * bpp).div_ceil(pad) * pad / 8;
    if data.len() < stride * h {
        return Err(format!(
            "the server sent {} bytes for a {w}x{h} image of {bpp}-bit pixels",
            data.len()
        ));
    }
    let channel = |p: u32, mask: u32| -> u8 {
        if mask == 0 {
            return 0;
        }
        let v = (p & mask) >> mask.trailing_zeros();
        let max = mask >> mask.trailing_zeros();
        ((v as u64 * 255 + max as u64 / 2) / max as u64) as u8
    };
    let mut out = Vec::with_capacity(w * h * 3);
    for row in data.chunks(stride).take(h) {
        for px in row[..w * bytes].chunks_exact(bytes) {
            let p = px.iter().enumerate().fold(0u32, |acc, (i, &b)| {
                let shift = if msb_first {
                    (bytes - 1 - i) * 8
                } else {
                    i * 8
                };
                acc | (b as u32) << shift
            });
            out.extend(masks.iter().map(|&m| channel(p, m)));
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pixels_follow_the_byte_order_masks_and_row_padding() {
        // Two 32-bit pixels per row, rows padded to 32 bits (no padding), little-endian BGRX.
        let data = [10, 20, 30, 0, 40, 50, 60, 0, 1, 2, 3, 0, 4, 5, 6, 0];
        let masks = [0xff0000, 0x00ff00, 0x0000ff];
        let rgb = to_rgb(&data, (2, 2), 32, 32, false, masks).unwrap();
        assert_eq!(rgb, [30, 20, 10, 60, 50, 40, 3, 2, 1, 6, 5, 4]);
        // The same pixels big-endian: XRGB.
        let be = [0, 30, 20, 10, 0, 60, 50, 40, 0, 3, 2, 1, 0, 6, 5, 4];
        assert_eq!(to_rgb(&be, (2, 2), 32, 32, true, masks).unwrap(), rgb);
        // 24-bit pixels, one per row, rows padded to 32 bits.
        let packed = [10, 20, 30, 99, 1, 2, 3, 99];
        assert_eq!(
            to_rgb(&packed, (1, 2), 24, 32, false, masks).unwrap(),
            [30, 20, 10, 3, 2, 1]
        );
        // 5-6-5 masks are scaled to 8 bits.
        let p: u32 = 0xf800; // red at its most in 5-6-5
        let d = p.to_le_bytes();
        assert_eq!(
            to_rgb(&d, (1, 1), 32, 32, false, [0xf800, 0x07e0, 0x001f]).unwrap(),
            [255, 0, 0]
        );
        // Too few bytes is an error, not a panic.
        assert!(to_rgb(&data[..8], (2, 2), 32, 32, false, masks).is_err());
    }

    #[test]
    fn no_display_says_to_pass_the_image() {
        if std::env::var_os("DISPLAY").is_some() {
            return;
        }
        let e = capture().err().unwrap().to_string();
        assert!(e.contains("DISPLAY") && e.contains("image"), "{e}");
    }
}
