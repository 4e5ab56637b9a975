//! The quick reproduction's `report.html` in a real browser: headless Chromium opens it, and the
//! page's own check (a script the report carries) says every figure and animation drew an SVG
//! of non-zero size and the page fits a 1280 px window without scrolling sideways; a screenshot
//! of it is not blank.
//!
//! Opt-in: runs when `SAFESWIM_CHROMIUM` names the browser (`.ci/run` installs Debian's
//! `chromium`); otherwise it says it is skipped and passes. With `SAFESWIM_SCREENSHOT_OUT=DIR`
//! the screenshot is copied there to be looked at.

mod common;

use common::{safeswim, text};
use std::path::Path;
use std::process::Command;

/// Chromium headless as a test harness wants it: no sandbox (root in CI), no GPU, no network
/// chatter, a throwaway profile, and virtual time so looping animations do not keep it waiting.
fn chromium(browser: &str, profile: &Path) -> Command {
    let mut c = Command::new(browser);
    c.args([
        "--headless",
        "--no-sandbox",
        "--disable-gpu",
        "--disable-quic",
        "--no-first-run",
        "--disable-background-networking",
        "--disable-component-update",
        "--disable-sync",
        "--hide-scrollbars",
        "--virtual-time-budget=10000",
    ])
    .arg(format!("--user-data-dir={}", profile.display()));
    c
}

/// Runs the browser on `args`. Headless Chromium now and then dies of a signal while starting
/// (a SIGSEGV seen once in CI, before it had read the page); such a run says nothing about the
/// report, so it is started again with a fresh profile, up to three times in all.
fn run_browser(browser: &str, profile: &Path, args: &[&str]) -> std::process::Output {
    let mut attempt = 0;
    loop {
        let o = chromium(browser, &profile.with_extension(attempt.to_string()))
            .args(args)
            .output()
            .expect("the browser runs");
        attempt += 1;
        if o.status.code().is_some() || attempt == 3 {
            return o;
        }
        eprintln!("the browser was killed ({}), starting it again", o.status);
    }
}

#[test]
fn the_quick_report_renders_in_a_real_browser() {
    let Ok(browser) = std::env::var("SAFESWIM_CHROMIUM") else {
        eprintln!("skipped: set SAFESWIM_CHROMIUM to a Chromium binary (e.g. /usr/bin/chromium)");
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("quick");
    let o = safeswim(&["reproduce", "--profile", "quick", "--no-progress", "--out", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", text(&o));
    let page = format!("file://{}", out.join("report.html").display());
    let figures = std::fs::read_to_string(out.join("report.md")).unwrap().matches("![").count();
    assert!(figures >= 20, "the report should have its figures and animations: {figures}");

    let dom = run_browser(&browser, &dir.path().join("profile-dom"), &["--window-size=1280,900", "--dump-dom", &page]);
    let dom_text = String::from_utf8_lossy(&dom.stdout);
    let start = dom_text.find("<pre id=\"selfcheck\" hidden=\"\">").unwrap_or_else(|| {
        panic!("no self-check in the DOM (status {}): {}", dom.status, String::from_utf8_lossy(&dom.stderr))
    });
    let json = &dom_text[start..];
    let json = &json[json.find('>').unwrap() + 1..json.find("</pre>").unwrap()];
    let check: serde_json::Value = serde_json::from_str(&json.replace("&quot;", "\"")).unwrap();
    eprintln!("self-check: {check}");
    assert_eq!(check["figures"].as_u64().unwrap() as usize, figures, "{check}");
    assert_eq!(check["drawn"], check["figures"], "every figure drew: {check}");
    assert_eq!(check["broken"], 0, "{check}");
    assert!(check["scrollWidth"].as_u64().unwrap() <= 1280, "the page is wider than the window: {check}");

    let shot = dir.path().join("report.png");
    let shot_arg = format!("--screenshot={}", shot.display());
    let o = run_browser(&browser, &dir.path().join("profile-shot"), &["--window-size=1280,2400", &shot_arg, &page]);
    assert!(shot.exists(), "no screenshot: {}", String::from_utf8_lossy(&o.stderr));
    let decoder = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(&shot).unwrap()));
    let mut reader = decoder.read_info().unwrap();
    let mut buf = vec![0; reader.output_buffer_size().unwrap()];
    let info = reader.next_frame(&mut buf).unwrap();
    assert_eq!((info.width, info.height), (1280, 2400));
    let px = info.color_type.samples();
    let pixels: Vec<&[u8]> = buf[..info.buffer_size()].chunks_exact(px).collect();
    let white = pixels.iter().filter(|p| p[..3].iter().all(|&c| c > 245)).count();
    let colours: std::collections::HashSet<[u8; 3]> = pixels.iter().map(|p| [p[0], p[1], p[2]]).collect();
    let inked = 1.0 - white as f64 / pixels.len() as f64;
    eprintln!("screenshot: {} colours, {:.1} % not white", colours.len(), 100.0 * inked);
    assert!(colours.len() > 50 && inked > 0.03, "the page looks blank");
    if let Ok(keep) = std::env::var("SAFESWIM_SCREENSHOT_OUT") {
        std::fs::copy(&shot, Path::new(&keep).join("report.png")).unwrap();
    }
}
