//! The report page (`index.html`) opened in a real browser: headless Chromium (Debian
//! `chromium`, which `./test.sh` installs) loads it from disk, the page's own script writes what
//! loaded into `#page-check` (`cli/src/report.rs`), and `--dump-dom` hands that back.
//!
//! Without a browser on `PATH` (or `DRAGONPATH_CHROMIUM`) the check is skipped with a message,
//! unless `DRAGONPATH_REQUIRE_CHROMIUM=1` (as `./test.sh` sets), where that is a failure.

#![allow(dead_code)] // each test binary uses part of it

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// What the page's self-check wrote.
#[derive(Debug)]
pub struct PageCheck {
    /// "ok", "fail", or "pending" when the script never ran.
    pub result: String,
    /// Images decoded / images in the page / images it was written with.
    pub images: [u32; 3],
    /// Figures drawn / figures in the page / figures it was written with.
    pub figures: [u32; 3],
    /// Script and load errors, " | "-separated.
    pub errors: String,
}

/// The browser to use, if any (see the module docs).
pub fn chromium() -> Option<PathBuf> {
    let found = std::env::var_os("DRAGONPATH_CHROMIUM")
        .map(PathBuf::from)
        .or_else(|| {
            let path = std::env::var_os("PATH")?;
            ["chromium", "chromium-browser"].iter().find_map(|n| {
                std::env::split_paths(&path)
                    .map(|d| d.join(n))
                    .find(|p| p.is_file())
            })
        });
    if found.is_none() {
        assert!(
            std::env::var("DRAGONPATH_REQUIRE_CHROMIUM").as_deref() != Ok("1"),
            "DRAGONPATH_REQUIRE_CHROMIUM=1 but no chromium on PATH (apt-get install chromium)"
        );
        eprintln!("no chromium on PATH: the browser check of the report is skipped");
    }
    found
}

/// The value of attribute `name` in `tag` (a start tag as Chromium serializes it).
fn attr(tag: &str, name: &str) -> Option<String> {
    let key = format!(" {name}=\"");
    let from = tag.find(&key)? + key.len();
    let len = tag[from..].find('"')?;
    Some(tag[from..from + len].to_string())
}

fn counts(tag: &str, name: &str) -> [u32; 3] {
    let v: Vec<u32> = attr(tag, name)
        .unwrap_or_default()
        .split('/')
        .filter_map(|x| x.parse().ok())
        .collect();
    match v[..] {
        [a, b, c] => [a, b, c],
        _ => [0; 3],
    }
}

/// Opens `page` in headless Chromium, lets its scripts run (virtual time), and reads back the
/// self-check; with `screenshot`, also saves a 1280 × 4000 screenshot there.
pub fn check_page(browser: &Path, page: &Path, screenshot: Option<&Path>) -> PageCheck {
    let page = std::fs::canonicalize(page).expect("the page exists");
    let profile = std::env::temp_dir().join(format!(
        "dp-chromium-{}-{}",
        std::process::id(),
        page.file_name().unwrap().to_string_lossy()
    ));
    let mut cmd = Command::new(browser);
    cmd.args([
        "--headless",
        "--no-sandbox",
        "--disable-gpu",
        "--hide-scrollbars",
        "--no-first-run",
        "--virtual-time-budget=5000",
        "--window-size=1280,4000",
    ])
    .arg(format!("--user-data-dir={}", profile.display()));
    if let Some(s) = screenshot {
        cmd.arg(format!("--screenshot={}", s.display()));
    }
    let dump = tempfile(&page, "dom");
    let mut child = cmd
        .arg("--dump-dom")
        .arg(format!("file://{}", page.display()))
        .stdout(std::fs::File::create(&dump).unwrap())
        .stderr(Stdio::null())
        .spawn()
        .expect("chromium starts");
    let t0 = Instant::now();
    while child.try_wait().unwrap().is_none() {
        if t0.elapsed() > Duration::from_secs(90) {
            let _ = child.kill();
            panic!("chromium did not finish within 90 s on {}", page.display());
        }
        std::thread::sleep(Duration::from_millis(50));
    }
    let dom = std::fs::read_to_string(&dump).unwrap();
    let _ = std::fs::remove_file(&dump);
    let _ = std::fs::remove_dir_all(&profile);
    let at = dom
        .find("<p id=\"page-check\"")
        .unwrap_or_else(|| panic!("no #page-check in the DOM of {}", page.display()));
    let tag = &dom[at..at + dom[at..].find('>').unwrap()];
    PageCheck {
        result: attr(tag, "data-result").unwrap_or_default(),
        images: counts(tag, "data-images"),
        figures: counts(tag, "data-figures"),
        errors: attr(tag, "data-errors").unwrap_or_default(),
    }
}

fn tempfile(page: &Path, ext: &str) -> PathBuf {
    page.with_extension(format!("{}.{ext}", std::process::id()))
}

/// Asserts the page loaded every image and drew every figure without errors; returns the
/// check (`None` when no browser is available).
pub fn assert_page_loads(page: &Path, screenshot: Option<&Path>) -> Option<PageCheck> {
    let browser = chromium()?;
    if let Some(dir) = screenshot.and_then(Path::parent) {
        std::fs::create_dir_all(dir).unwrap();
    }
    let c = check_page(&browser, page, screenshot);
    println!("{}: {c:?}", page.display());
    assert_eq!(c.result, "ok", "{}: {c:?}", page.display());
    assert!(c.figures[1] > 0, "a report without figures: {c:?}");
    assert_eq!(c.images[0], c.images[2], "{c:?}");
    assert_eq!(c.figures[0], c.figures[2], "{c:?}");
    assert!(c.errors.is_empty(), "{c:?}");
    if let Some(s) = screenshot {
        let png = std::fs::read(s).expect("chromium saved the screenshot");
        assert!(png.starts_with(b"\x89PNG"), "{}", s.display());
    }
    Some(c)
}

/// The page's check must fail when the page is broken: a copy of `page` with one image's data
/// corrupted, and one with a script error, both judged failed.
pub fn assert_check_catches_broken_pages(page: &Path) {
    let Some(browser) = chromium() else { return };
    let html = std::fs::read_to_string(page).unwrap();
    let png = "data:image/png;base64,iVBORw0KGgo";
    assert!(html.contains(png), "the page inlines PNGs");
    let broken = tempfile(page, "broken-image.html");
    std::fs::write(
        &broken,
        html.replacen(png, "data:image/png;base64,AAAAAAAAAAAA", 1),
    )
    .unwrap();
    let c = check_page(&browser, &broken, None);
    let _ = std::fs::remove_file(&broken);
    println!("with a corrupt image: {c:?}");
    assert_eq!(
        c.result, "fail",
        "a corrupt image must fail the check: {c:?}"
    );
    assert_eq!(
        c.images[0] + 1,
        c.images[1],
        "one image fewer decoded: {c:?}"
    );

    let thrown = tempfile(page, "script-error.html");
    std::fs::write(
        &thrown,
        html.replacen("</main>", "<script>no_such_function();</script></main>", 1),
    )
    .unwrap();
    let c = check_page(&browser, &thrown, None);
    let _ = std::fs::remove_file(&thrown);
    println!("with a script error: {c:?}");
    assert_eq!(
        c.result, "fail",
        "a script error must fail the check: {c:?}"
    );
    assert!(c.errors.contains("no_such_function"), "{c:?}");
}

/// Where screenshots go: `$CARGO_TARGET_DIR` (relative to the workspace, as `./test.sh` reads
/// it) or the workspace's `target/`.
pub fn target_dir() -> PathBuf {
    let workspace = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    workspace.join(std::env::var_os("CARGO_TARGET_DIR").unwrap_or_else(|| "target".into()))
}
