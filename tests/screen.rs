//! Screen capture under a real X server (Xvfb) showing a known picture: the captured pixels equal what the
//! picture put there, `gta1 ground --screen` answers in the display's pixels, and the MCP tool's
//! `screen: true` captures it too.
//!
//! Needs `Xvfb` (Debian's `xvfb`); skipped without it unless `GTA1_REQUIRE_XVFB=1` (CI). The MCP part needs
//! `GTA1_PYTHON` with the `mcp` package (as tests/mcp.rs).

mod common;

use common::fixtures;
use serde_json::Value;
use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};
use x11rb::connection::Connection;
use x11rb::protocol::xproto::{ChangeGCAux, ConnectionExt, CreateGCAux, Rectangle};

const W: u16 = 320;
const H: u16 = 200;

/// The picture: four coloured quadrants and a white 10×10 square at (40, 30).
fn expected(x: u32, y: u32) -> [u8; 3] {
    if (40..50).contains(&x) && (30..40).contains(&y) {
        return [255, 255, 255];
    }
    match (x < W as u32 / 2, y < H as u32 / 2) {
        (true, true) => [220, 20, 60],
        (false, true) => [10, 200, 30],
        (true, false) => [30, 60, 230],
        (false, false) => [200, 100, 50],
    }
}

struct Xvfb(Child);

impl Drop for Xvfb {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

/// An Xvfb on a free display number, and that number.
fn xvfb() -> Option<(Xvfb, String)> {
    let found = Command::new("Xvfb")
        .arg("-help")
        .stderr(Stdio::null())
        .status()
        .is_ok();
    if !found {
        assert!(
            std::env::var("GTA1_REQUIRE_XVFB").as_deref() != Ok("1"),
            "GTA1_REQUIRE_XVFB=1 but Xvfb is not installed (apt-get install xvfb)"
        );
        eprintln!("skipped: no Xvfb (apt-get install xvfb)");
        return None;
    }
    let n = (90..400)
        .find(|n| {
            !Path::new(&format!("/tmp/.X11-unix/X{n}")).exists()
                && !Path::new(&format!("/tmp/.X{n}-lock")).exists()
        })
        .expect("no free X display number");
    let child = Command::new("Xvfb")
        .arg(format!(":{n}"))
        .args([
            "-screen",
            "0",
            &format!("{W}x{H}x24"),
            "-nolisten",
            "tcp",
            "-noreset",
        ])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let x = Xvfb(child);
    let t = Instant::now();
    while !Path::new(&format!("/tmp/.X11-unix/X{n}")).exists() {
        assert!(t.elapsed() < Duration::from_secs(20), "Xvfb did not start");
        std::thread::sleep(Duration::from_millis(50));
    }
    Some((x, format!(":{n}")))
}

/// Paints the picture on the root window, in pixel values made from the screen's visual masks.
fn paint(display: &str) {
    let (conn, screen_num) = x11rb::connect(Some(display)).unwrap();
    let screen = &conn.setup().roots[screen_num];
    let visual = screen
        .allowed_depths
        .iter()
        .flat_map(|d| d.visuals.iter())
        .find(|v| v.visual_id == screen.root_visual)
        .unwrap();
    let pixel = |[r, g, b]: [u8; 3]| {
        let put = |c: u8, mask: u32| ((c as u32) << mask.trailing_zeros()) & mask;
        put(r, visual.red_mask) | put(g, visual.green_mask) | put(b, visual.blue_mask)
    };
    let gc = conn.generate_id().unwrap();
    conn.create_gc(gc, screen.root, &CreateGCAux::new())
        .unwrap();
    let (hw, hh) = (W as i16 / 2, H as i16 / 2);
    let rects = [
        (0, 0, [220, 20, 60]),
        (hw, 0, [10, 200, 30]),
        (0, hh, [30, 60, 230]),
        (hw, hh, [200, 100, 50]),
    ];
    for (x, y, colour) in rects {
        conn.change_gc(gc, &ChangeGCAux::new().foreground(pixel(colour)))
            .unwrap();
        let r = Rectangle {
            x,
            y,
            width: W / 2,
            height: H / 2,
        };
        conn.poly_fill_rectangle(screen.root, gc, &[r]).unwrap();
    }
    conn.change_gc(gc, &ChangeGCAux::new().foreground(pixel([255, 255, 255])))
        .unwrap();
    let square = Rectangle {
        x: 40,
        y: 30,
        width: 10,
        height: 10,
    };
    conn.poly_fill_rectangle(screen.root, gc, &[square])
        .unwrap();
    // A round trip: every drawing request before it has been carried out.
    conn.get_input_focus().unwrap().reply().unwrap();
}

#[test]
fn the_screen_is_captured_in_its_own_pixels() {
    let Some((_x, display)) = xvfb() else { return };
    paint(&display);

    // This test binary holds this one test: setting the variable races with nothing.
    std::env::set_var("DISPLAY", &display);
    let shot = gta1::screen::capture().unwrap();
    assert_eq!((shot.width, shot.height), (W as u32, H as u32));
    let img = image::load_from_memory(&shot.png).unwrap().to_rgb8();
    assert_eq!(img.dimensions(), (W as u32, H as u32));
    for (x, y, p) in img.enumerate_pixels() {
        assert_eq!(p.0, expected(x, y), "pixel ({x}, {y})");
    }

    // `gta1 ground --screen`: the point in the display's pixels.
    let o = Command::new(env!("CARGO_BIN_EXE_gta1"))
        .args([
            "ground",
            "--screen",
            "--json",
            "--profile",
            "gta1-7b",
            "--model",
        ])
        .arg(fixtures().join("tiny-scripted"))
        .arg("the Save button")
        .env("DISPLAY", &display)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["original"], serde_json::json!({"width": W, "height": H}));
    let rw = v["resized"]["width"].as_f64().unwrap();
    let rh = v["resized"]["height"].as_f64().unwrap();
    assert!(
        (v["x"].as_f64().unwrap() - 12.0 * W as f64 / rw).abs() < 1e-9,
        "{v}"
    );
    assert!(
        (v["y"].as_f64().unwrap() - 34.0 * H as f64 / rh).abs() < 1e-9,
        "{v}"
    );

    // A display that is not there: a clear error, exit 2.
    let o = Command::new(env!("CARGO_BIN_EXE_gta1"))
        .args(["ground", "--screen", "--profile", "gta1-7b", "--model"])
        .arg(fixtures().join("tiny-scripted"))
        .arg("the Save button")
        .env("DISPLAY", ":399")
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("cannot connect") && err.contains("--image"),
        "{err}"
    );

    // The MCP tool's `screen: true` over stdio (tests/mcp_client.py's sixth call).
    let Some(py) = common::python_with("mcp") else {
        assert!(
            std::env::var("GTA1_REQUIRE_MCP").as_deref() != Ok("1"),
            "GTA1_REQUIRE_MCP=1 but GTA1_PYTHON has no `mcp` package"
        );
        return;
    };
    let dir = std::env::temp_dir().join(format!("gta1-screen-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let shot = fixtures().join("image_a.png");
    std::fs::write(dir.join("notes.png"), "not an image").unwrap();
    let o = Command::new(py)
        .arg(Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/mcp_client.py"))
        .args([&shot, &shot, &dir.join("notes.png")])
        .arg("--stdio")
        .arg(env!("CARGO_BIN_EXE_gta1"))
        .args(["mcp", "--profile", "gta1-7b", "--model"])
        .arg(fixtures().join("tiny-scripted"))
        .env("DISPLAY", &display)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let report: Value = serde_json::from_slice(&o.stdout).unwrap();
    let screen = &report["calls"][5];
    assert_eq!(screen["args"]["screen"], true);
    assert!(!screen["is_error"].as_bool().unwrap(), "{screen}");
    assert_eq!(
        screen["structured"]["original"],
        serde_json::json!({"width": W, "height": H})
    );
    assert!(
        screen["texts"][0]
            .as_str()
            .unwrap()
            .contains("in the 320×200 screenshot"),
        "{screen}"
    );
}
