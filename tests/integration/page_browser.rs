//! The web page in a real browser: headless Chromium (Debian's `chromium`, or the binary
//! LATTICERAY_CHROMIUM names) drives the page of a live server over the DevTools protocol:
//! uploads a NIfTI file through the form, renders it, waits for the image, turns the
//! camera with the keyboard, checks the DOM and a screenshot; with a token set, the page
//! asks for it and works once it is entered. With CI set, a browser that cannot start is
//! a failure; without, a missing browser skips the tests with a line on stderr.

use std::path::PathBuf;
use std::time::{Duration, Instant};

use chromiumoxide::cdp::browser_protocol::dom::SetFileInputFilesParams;
use chromiumoxide::cdp::browser_protocol::input::{
    DispatchMouseEventParams, DispatchMouseEventType, MouseButton,
};
use chromiumoxide::cdp::browser_protocol::page::CaptureScreenshotFormat;
use chromiumoxide::handler::viewport::Viewport;
use chromiumoxide::page::ScreenshotParams;
use chromiumoxide::{Browser, BrowserConfig, Page};
use futures_util::StreamExt;
use latticeray::volume::ingest::{DType, Endian};
use serde_json::Value;

use crate::support::ingest::scratch_path;
use crate::support::nifti::Nii;
use crate::support::server::TestServer;

const WIDTH: u32 = 1280;
const HEIGHT: u32 = 1100;
const WAIT: Duration = Duration::from_secs(90);

/// The browser binary: LATTICERAY_CHROMIUM, else `chromium` or `chromium-browser` on PATH.
fn chromium() -> Option<PathBuf> {
    if let Some(path) = std::env::var_os("LATTICERAY_CHROMIUM") {
        return Some(PathBuf::from(path));
    }
    let path = std::env::var_os("PATH")?;
    std::env::split_paths(&path)
        .flat_map(|dir| ["chromium", "chromium-browser"].map(|name| dir.join(name)))
        .find(|p| p.is_file())
}

fn in_ci() -> bool {
    std::env::var_os("CI").is_some_and(|v| !v.is_empty())
}

/// A headless browser and the task that carries its DevTools messages; None (after a line
/// on stderr) when there is no browser and this is not CI.
async fn launch(name: &str) -> Option<(Browser, tokio::task::JoinHandle<()>)> {
    let Some(executable) = chromium() else {
        assert!(
            !in_ci(),
            "CI is set but no chromium is installed (apt-get install chromium, or set \
             LATTICERAY_CHROMIUM)"
        );
        eprintln!("page_browser: no chromium on PATH; browser test {name} skipped");
        return None;
    };
    let profile = scratch_path(&format!("chromium-{name}"));
    let config = BrowserConfig::builder()
        .chrome_executable(&executable)
        .no_sandbox()
        .user_data_dir(&profile)
        .args(["--disable-dev-shm-usage", "--disable-gpu"])
        .window_size(WIDTH, HEIGHT)
        .viewport(Viewport {
            width: WIDTH,
            height: HEIGHT,
            ..Viewport::default()
        })
        .launch_timeout(Duration::from_secs(60))
        .build()
        .expect("browser config");
    let (browser, mut handler) = Browser::launch(config)
        .await
        .unwrap_or_else(|e| panic!("{} does not start: {e}", executable.display()));
    let events = tokio::spawn(async move { while handler.next().await.is_some() {} });
    Some((browser, events))
}

async fn eval(page: &Page, expression: &str) -> Value {
    page.evaluate(expression)
        .await
        .unwrap_or_else(|e| panic!("evaluating {expression}: {e}"))
        .into_value()
        .unwrap_or(Value::Null)
}

/// Polls `expression` until it is truthy; returns its value.
async fn wait_until(page: &Page, expression: &str, what: &str) -> Value {
    let start = Instant::now();
    loop {
        let v = eval(page, expression).await;
        if !matches!(v, Value::Null | Value::Bool(false)) && v != "" && v != 0 {
            return v;
        }
        let announced = eval(page, "document.getElementById('announce').textContent").await;
        assert!(
            start.elapsed() < WAIT,
            "waited {WAIT:?} for {what}; the page says {announced}"
        );
        tokio::time::sleep(Duration::from_millis(100)).await;
    }
}

/// A JS expression: whether the element takes room on the page (not hidden by any rule).
fn shown(selector: &str) -> String {
    format!("(getComputedStyle(document.querySelector({selector:?})).display !== 'none')")
}

async fn click(page: &Page, selector: &str) {
    page.find_element(selector)
        .await
        .unwrap_or_else(|e| panic!("{selector}: {e}"))
        .click()
        .await
        .unwrap_or_else(|e| panic!("clicking {selector}: {e}"));
}

async fn set_value(page: &Page, selector: &str, value: &str) {
    let js = format!(
        "(() => {{ const e = document.querySelector({selector:?}); e.value = {value:?}; \
         e.dispatchEvent(new Event('change')); return e.value; }})()"
    );
    assert_eq!(eval(page, &js).await, value, "{selector}");
}

/// A mouse drag of `dx` pixels to the right across the middle of `selector`.
async fn drag(page: &Page, selector: &str, dx: f64) {
    let centre = page
        .find_element(selector)
        .await
        .expect("element")
        .clickable_point()
        .await
        .expect("point");
    let steps = [
        (DispatchMouseEventType::MousePressed, 0.0, 1),
        (DispatchMouseEventType::MouseMoved, dx / 2.0, 1),
        (DispatchMouseEventType::MouseMoved, dx, 1),
        (DispatchMouseEventType::MouseReleased, dx, 0),
    ];
    for (kind, x, buttons) in steps {
        let event = DispatchMouseEventParams::builder()
            .r#type(kind)
            .x(centre.x + x)
            .y(centre.y)
            .button(MouseButton::Left)
            .buttons(buttons)
            .click_count(1)
            .build()
            .expect("mouse event");
        page.execute(event).await.expect("mouse");
    }
}

/// The id of the job the viewer follows once it is another than `than`.
async fn next_job(page: &Page, than: &str) -> String {
    let js = format!("(d => d !== {than:?} && d)(document.getElementById('viewer').dataset.job)");
    let next = wait_until(page, &js, "the turned view's job").await;
    next.as_str().expect("id").to_string()
}

/// A 20³ u8 NIfTI of a soft ball (radius about 7) at the box centre.
fn ball_nifti() -> PathBuf {
    let n = 20usize;
    let mut header = Nii::new([n, n, n], DType::U8, Endian::Little);
    header.pixdim = [1.0, 1.0, 1.0, 1.0, 1.0, 0.0, 0.0, 0.0];
    let c = (n - 1) as f64 / 2.0;
    let mut data = Vec::with_capacity(n * n * n);
    for k in 0..n {
        for j in 0..n {
            for i in 0..n {
                let r = [i, j, k].map(|x| x as f64 - c);
                let r = (r[0] * r[0] + r[1] * r[1] + r[2] * r[2]).sqrt();
                data.push((255.0 * (8.0 - r).clamp(0.0, 2.0) / 2.0) as u8);
            }
        }
    }
    let path = scratch_path("page-ball.nii");
    std::fs::write(&path, header.file(&data)).expect("write the NIfTI file");
    path
}

/// Sets the job form to a small image and submits it; returns the submitted job's id
/// once its image has decoded in the viewer.
async fn render_from_form(page: &Page) -> String {
    set_value(page, "#job-size", "128").await;
    set_value(page, "#job-lattice", "bcc").await;
    click(page, "#job-form button[type=submit]").await;
    let id = wait_until(
        page,
        "document.getElementById('viewer').dataset.job",
        "a job",
    )
    .await;
    let id = id.as_str().expect("job id").to_string();
    wait_for_image(page, &id).await;
    id
}

/// Waits until the viewer shows job `id` succeeded with its decoded image.
async fn wait_for_image(page: &Page, id: &str) {
    let shown = format!(
        "(() => {{ const img = document.getElementById('viewer-image'); \
         const status = document.getElementById('viewer-status').textContent; \
         return document.getElementById('viewer').dataset.job === {id:?} \
         && status.includes('succeeded') && img.complete && img.naturalWidth > 0 \
         && img.alt.includes({short:?}); }})()",
        short = &id[..12]
    );
    wait_until(page, &shown, &format!("the image of {id}")).await;
}

/// A full-page PNG screenshot, checked to decode at the window size and to hold more than
/// a blank page: many colours, and the viewer's rendered sphere among them.
async fn checked_screenshot(page: &Page, name: &str) -> image::RgbImage {
    let png = page
        .screenshot(
            ScreenshotParams::builder()
                .format(CaptureScreenshotFormat::Png)
                .full_page(true)
                .build(),
        )
        .await
        .expect("screenshot");
    assert!(png.starts_with(b"\x89PNG\r\n\x1a\n"), "not a PNG");
    let path = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(format!("{name}.png"));
    std::fs::write(&path, &png).expect("write the screenshot");
    eprintln!("page_browser: screenshot {}", path.display());
    let shot = image::load_from_memory(&png).expect("decode").to_rgb8();
    assert_eq!(shot.width(), WIDTH, "screenshot width");
    assert!(
        shot.height() >= HEIGHT / 2,
        "screenshot height {}",
        shot.height()
    );
    let colours: std::collections::HashSet<[u8; 3]> = shot.pixels().map(|p| p.0).collect();
    assert!(
        colours.len() > 200,
        "{} colours: a blank page",
        colours.len()
    );
    shot
}

/// The viewer image's box in the screenshot holds the black background and a lit surface.
async fn assert_image_rendered(page: &Page, shot: &image::RgbImage) {
    let rect = eval(
        page,
        "(() => { const r = document.getElementById('viewer-image').getBoundingClientRect(); \
         return [r.left + scrollX, r.top + scrollY, r.width, r.height]; })()",
    )
    .await;
    let r: Vec<f64> = serde_json::from_value(rect).expect("rect");
    let (mut black, mut lit) = (0, 0);
    for y in (r[1] as u32)..((r[1] + r[3]) as u32).min(shot.height()) {
        for x in (r[0] as u32)..((r[0] + r[2]) as u32).min(shot.width()) {
            let p = shot.get_pixel(x, y).0;
            let sum: u32 = p.iter().map(|&c| c as u32).sum();
            black += (sum < 30) as u32;
            lit += (sum > 150) as u32;
        }
    }
    let area = (r[2] * r[3]) as u32;
    assert!(area > 100 * 100, "viewer image {r:?}");
    assert!(
        black > area / 10 && lit > area / 50,
        "black {black}, lit {lit} of {area}"
    );
}

fn run(test: impl std::future::Future<Output = ()>) {
    tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .expect("runtime")
        .block_on(test);
}

#[test]
fn page_uploads_a_nifti_renders_it_and_turns_the_camera() {
    let server = TestServer::start("page-browser", |_| {});
    let nifti = ball_nifti();
    run(async {
        let Some((mut browser, events)) = launch("upload").await else {
            return;
        };
        let page = browser
            .new_page(format!("http://{}/", server.addr))
            .await
            .expect("page");
        wait_until(&page, "document.readyState === 'complete'", "the page").await;
        assert_eq!(eval(&page, "document.title").await, "latticeray");
        for (selector, visible) in [("#token-form", false), ("#viewer", false)] {
            assert_eq!(eval(&page, &shown(selector)).await, visible, "{selector}");
        }

        let input = page.find_element("#upload-file").await.expect("file input");
        page.execute(
            SetFileInputFilesParams::builder()
                .files(vec![nifti.display().to_string()])
                .backend_node_id(input.backend_node_id)
                .build()
                .expect("params"),
        )
        .await
        .expect("set the file");
        click(&page, "#upload-form button[type=submit]").await;
        let volume = wait_until(
            &page,
            "document.getElementById('job-volume').value",
            "the uploaded volume in the job form",
        )
        .await;
        let listed = eval(&page, "document.getElementById('volume-list').textContent").await;
        assert!(
            listed.as_str().unwrap_or("").contains("20×20×20 samples"),
            "volume list: {listed}"
        );
        set_value(&page, "#job-iso", "128").await;

        let id = render_from_form(&page).await;
        assert!(id.starts_with("job_"), "{id}");
        let scene = crate::support::server::get(server.addr, &format!("/v1/jobs/{id}")).json();
        assert_eq!(
            scene["scene"]["volume"], volume,
            "the job renders the upload"
        );
        assert_eq!(scene["scene"]["iso"], 128.0);
        let image = eval(
            &page,
            "[document.getElementById('viewer-image').naturalWidth, \
             document.getElementById('viewer-image').naturalHeight]",
        )
        .await;
        assert_eq!(
            image,
            serde_json::json!([128, 128]),
            "the job's PNG decoded"
        );
        let row = format!("document.querySelector('[data-key=\"{id}\"]')");
        let status = eval(
            &page,
            &format!("{row}.querySelector('.status').textContent"),
        )
        .await;
        assert_eq!(status, "succeeded 100%", "the job's status as text");
        wait_until(
            &page,
            &format!("{row}.querySelector('.thumb').naturalWidth > 0"),
            "the job's thumbnail",
        )
        .await;
        assert_eq!(
            eval(&page, &shown("#viewer")).await,
            true,
            "the viewer shows"
        );
        let stats = eval(&page, "document.getElementById('viewer-stats').textContent").await;
        assert!(
            stats.as_str().unwrap_or("").contains("rays16384"),
            "{stats}"
        );
        let shot = checked_screenshot(&page, "page-upload").await;
        assert_image_rendered(&page, &shot).await;

        // The arrow key on the focused image submits the next view from the cached surface.
        page.find_element("#viewer-image")
            .await
            .expect("image")
            .focus()
            .await
            .expect("focus")
            .press_key("ArrowLeft")
            .await
            .expect("key");
        let next = next_job(&page, &id).await;
        wait_for_image(&page, &next).await;
        let job =
            |id: &str| crate::support::server::get(server.addr, &format!("/v1/jobs/{id}")).json();
        let eye = |v: &Value| -> Vec<f64> {
            serde_json::from_value(v["scene"]["camera"]["eye"].clone()).expect("eye")
        };
        let turned = job(&next);
        assert_ne!(eye(&turned), eye(&scene), "the camera turned");
        let cached = turned["stats"]["cached"].to_string();
        assert!(cached.contains("surface"), "cached stages {cached}");
        // So does a drag across the image, from the view on show.
        drag(&page, "#viewer-image", 80.0).await;
        let dragged = next_job(&page, &next).await;
        wait_for_image(&page, &dragged).await;
        let (a, b) = (eye(&turned), eye(&job(&dragged)));
        assert_ne!(a, b, "the drag turned the camera");
        assert!(
            (a[2] - b[2]).abs() < 1e-9,
            "a level drag keeps the height: {a:?} {b:?}"
        );

        browser.close().await.expect("close");
        let _ = browser.wait().await;
        events.abort();
    });
}

#[test]
fn page_asks_for_the_token_and_works_once_it_is_given() {
    let server = TestServer::start("page-browser-token", |c| c.token = Some("s3cret".into()));
    run(async {
        let Some((mut browser, events)) = launch("token").await else {
            return;
        };
        let page = browser
            .new_page(format!("http://{}/", server.addr))
            .await
            .expect("page");
        wait_until(&page, &shown("#token-form"), "the token form").await;
        let focused = eval(&page, "document.activeElement.id").await;
        assert_eq!(focused, "token-input", "the token field has the focus");
        page.find_element("#token-input")
            .await
            .expect("token input")
            .type_str("s3cret")
            .await
            .expect("type");
        click(&page, "#token-form button[type=submit]").await;
        wait_until(
            &page,
            &format!("!{}", shown("#token-form")),
            "the token form to go",
        )
        .await;
        assert_eq!(
            eval(&page, "sessionStorage.getItem('latticeray-token')").await,
            "s3cret"
        );

        set_value(&page, "#synthetic-size", "24").await;
        click(&page, "#synthetic-form button[type=submit]").await;
        wait_until(
            &page,
            "document.getElementById('job-volume').value",
            "the synthetic volume in the job form",
        )
        .await;
        render_from_form(&page).await;
        let asked = eval(&page, &shown("#token-form")).await;
        assert_eq!(asked, false, "the token was asked for once");
        checked_screenshot(&page, "page-token").await;

        browser.close().await.expect("close");
        let _ = browser.wait().await;
        events.abort();
    });
}
