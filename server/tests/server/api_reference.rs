//! The API's description as clients meet it: the OpenAPI document declares bearer security
//! exactly when the server has tokens, and the reference page at `/docs` renders every route
//! in headless Chromium with no network (robot cells are often air-gapped).

use std::io::Read;
use std::net::TcpListener;
use std::path::PathBuf;
use std::process::{Command, Stdio};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use crate::common::{Harness, TempDir, docs_page};
use reqwest::Method;
use serde_json::Value;

async fn server(tag: &str, tokens: &[&str]) -> Harness {
    let dir = TempDir::new(tag);
    let config = quill_server::config::ServerConfig {
        tokens: tokens.iter().map(|t| t.to_string()).collect(),
        ..crate::common::config(&dir)
    };
    Harness::with_config(Some(dir), config).await
}

async fn document(h: &Harness, token: Option<&str>) -> Value {
    let mut request = h.client.get(h.url("/openapi.json"));
    if let Some(token) = token {
        request = request.bearer_auth(token);
    }
    let response = request.send().await.unwrap();
    assert_eq!(response.status(), 200);
    response.json().await.unwrap()
}

/// Every operation of the document as (path, method, operation).
fn operations(document: &Value) -> Vec<(String, String, Value)> {
    let mut all = Vec::new();
    for (path, item) in document["paths"].as_object().unwrap() {
        for (method, operation) in item.as_object().unwrap() {
            all.push((path.clone(), method.clone(), operation.clone()));
        }
    }
    all
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn an_open_server_documents_no_security_and_a_guarded_one_documents_it_everywhere_it_applies()
{
    let open = server("openapi-open", &[]).await;
    let document_open = document(&open, None).await;
    assert!(
        document_open["components"].get("securitySchemes").is_none(),
        "{}",
        document_open["components"]
    );
    assert!(document_open.get("security").is_none());
    for (path, method, operation) in operations(&document_open) {
        // A short title for the reference's sidebar and headings, apart from the description.
        let summary = operation["summary"].as_str().unwrap_or_default();
        assert!(
            !summary.is_empty() && summary.len() <= 60 && !summary.contains('\n'),
            "{method} {path} needs a one-line summary of at most 60 characters: {summary:?}"
        );
        assert!(
            operation.get("security").is_none(),
            "{method} {path} demands security on a server without tokens"
        );
        for status in ["401", "403"] {
            assert!(
                operation["responses"].get(status).is_none(),
                "{method} {path} documents {status} on a server without tokens"
            );
        }
    }
    // What the open document promises holds: a /v1 route answers without a token.
    let listed = open.send(Method::GET, "/v1/skills").await;
    assert_eq!(listed.status(), 200);
    open.stop().await;

    let guarded = server("openapi-guarded", &["rw:guarded-secret-1"]).await;
    let unauthorised = guarded.send(Method::GET, "/openapi.json").await;
    assert_eq!(unauthorised.status(), 401);
    let document_guarded = document(&guarded, Some("guarded-secret-1")).await;
    assert_eq!(
        document_guarded["components"]["securitySchemes"]["bearer"]["scheme"],
        "bearer"
    );
    let mut guarded_operations = 0;
    for (path, method, operation) in operations(&document_guarded) {
        let open_route = ["/healthz", "/readyz", "/metrics"].contains(&path.as_str());
        if open_route {
            assert!(operation.get("security").is_none(), "{method} {path}");
            continue;
        }
        guarded_operations += 1;
        assert_eq!(
            operation["security"],
            serde_json::json!([{"bearer": []}]),
            "{method} {path}"
        );
        assert!(
            operation["responses"].get("401").is_some(),
            "{method} {path}"
        );
        // And the server does what the document says.
        if method == "get" && !path.contains('{') {
            let answer = guarded.client.get(guarded.url(&path)).send().await.unwrap();
            assert_eq!(answer.status(), 401, "{method} {path} without a token");
        }
    }
    assert!(guarded_operations >= 15, "{guarded_operations}");
    // The two documents differ only in security: the same operations.
    let names = |d: &Value| {
        operations(d)
            .into_iter()
            .map(|(p, m, _)| format!("{m} {p}"))
            .collect::<Vec<_>>()
    };
    assert_eq!(names(&document_open), names(&document_guarded));
    guarded.stop().await;
}

/// Debian's Chromium, or `QUILL_CHROMIUM`; `None` outside CI when it is not installed.
fn chromium() -> Option<PathBuf> {
    if let Ok(path) = std::env::var("QUILL_CHROMIUM") {
        return Some(PathBuf::from(path));
    }
    let found = ["/usr/bin/chromium", "/usr/bin/chromium-browser"]
        .iter()
        .map(PathBuf::from)
        .find(|p| p.exists());
    match found {
        Some(path) => Some(path),
        None if std::env::var("CI").is_ok() => {
            panic!("CI must install chromium (.ci/run does, from Debian's packages)")
        }
        None => {
            eprintln!("chromium is not installed: `apt-get install chromium` to run this test");
            None
        }
    }
}

/// A proxy that answers nothing and records every request sent to it: Chromium sends it
/// everything that is not for loopback, so the record is what the page would have fetched
/// from other hosts.
fn recording_proxy() -> (u16, Arc<Mutex<Vec<String>>>) {
    let listener = TcpListener::bind("127.0.0.1:0").unwrap();
    let port = listener.local_addr().unwrap().port();
    let seen = Arc::new(Mutex::new(Vec::new()));
    let record = Arc::clone(&seen);
    std::thread::spawn(move || {
        for stream in listener.incoming() {
            let Ok(mut stream) = stream else { continue };
            let _ = stream.set_read_timeout(Some(Duration::from_secs(1)));
            let mut head = [0u8; 512];
            let n = stream.read(&mut head).unwrap_or(0);
            let line = String::from_utf8_lossy(&head[..n])
                .lines()
                .next()
                .unwrap_or_default()
                .to_string();
            record.lock().unwrap().push(line);
        }
    });
    (port, seen)
}

/// The host a proxied request line (`GET http://host/...` or `CONNECT host:443 ...`) is for.
fn requested_host(line: &str) -> String {
    let target = line.split_whitespace().nth(1).unwrap_or_default();
    let target = target
        .strip_prefix("http://")
        .or_else(|| target.strip_prefix("https://"))
        .unwrap_or(target);
    let authority = target.split('/').next().unwrap_or_default();
    authority.split(':').next().unwrap_or_default().to_string()
}

/// Chromium's own background services (clock, updates, accounts), which it calls whatever the
/// page is; none of them is something the page asked for.
fn browser_service(host: &str) -> bool {
    ["google.com", "googleapis.com", "gvt1.com", "gstatic.com"]
        .iter()
        .any(|domain| host == *domain || host.ends_with(&format!(".{domain}")))
}

/// The text a reader sees: the DOM without scripts and styles, tags removed.
fn rendered_text(dom: &str) -> String {
    let mut text = String::with_capacity(dom.len() / 4);
    let mut rest = dom;
    while let Some(open) = rest.find('<') {
        text.push_str(&rest[..open]);
        let tag = &rest[open..];
        let skip_to = ["script", "style"].iter().find_map(|name| {
            tag[1..]
                .starts_with(name)
                .then(|| tag.find(&format!("</{name}>")).map(|e| e + name.len() + 3))
                .flatten()
        });
        let end = skip_to.or_else(|| tag.find('>').map(|e| e + 1));
        match end {
            Some(end) => rest = &tag[end..],
            None => rest = "",
        }
    }
    text.push_str(rest);
    text.split_whitespace().collect::<Vec<_>>().join(" ")
}

/// Runs headless Chromium on `url` with no network but loopback (everything else goes to
/// the recording proxy on `proxy`), its standard output to `stdout` if given; asserts that
/// it finished well within two minutes.
async fn run_chromium(
    chromium: &std::path::Path,
    dir: &TempDir,
    proxy: u16,
    extra: &[String],
    url: &str,
    stdout: Option<&std::path::Path>,
) {
    let log_path = dir.0.join("chromium.log");
    let output = match stdout {
        Some(path) => Stdio::from(std::fs::File::create(path).unwrap()),
        None => Stdio::null(),
    };
    let mut child = Command::new(chromium)
        .args([
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--disable-quic",
            "--no-first-run",
            "--disable-background-networking",
            "--disable-component-update",
            "--disable-sync",
            "--virtual-time-budget=15000",
        ])
        .args(extra)
        .arg(format!(
            "--user-data-dir={}",
            dir.0.join("profile").display()
        ))
        // Everything not for loopback goes to the recording proxy, which answers nothing:
        // the browser has no network, and whatever the page tried to fetch is on record.
        .arg(format!("--proxy-server=http://127.0.0.1:{proxy}"))
        .arg(url)
        .stdin(Stdio::null())
        .stdout(output)
        .stderr(std::fs::File::create(&log_path).unwrap())
        .spawn()
        .unwrap();
    let deadline = Instant::now() + Duration::from_secs(120);
    let status = loop {
        if let Some(status) = child.try_wait().unwrap() {
            break status;
        }
        if Instant::now() > deadline {
            let _ = child.kill();
            panic!("chromium did not finish within 120 s");
        }
        tokio::time::sleep(Duration::from_millis(100)).await;
    };
    assert!(
        status.success(),
        "chromium failed: {}",
        std::fs::read_to_string(&log_path).unwrap_or_default()
    );
}

/// How much of a screenshot is ink: pixels darker than mid-grey (text, headings, code),
/// over the whole screen and right of the 300 px sidebar, where the reference itself is.
struct InkShare {
    whole: f64,
    content: f64,
}

impl InkShare {
    fn of(screen: &image::RgbImage) -> InkShare {
        let (width, height) = screen.dimensions();
        let (mut whole, mut content) = (0usize, 0usize);
        for (x, _, pixel) in screen.enumerate_pixels() {
            let [r, g, b] = pixel.0.map(f64::from);
            if 0.2126 * r + 0.7152 * g + 0.0722 * b < 128.0 {
                whole += 1;
                if x >= 300 {
                    content += 1;
                }
            }
        }
        let area = f64::from(width) * f64::from(height);
        InkShare {
            whole: whole as f64 / area,
            content: content as f64 / area,
        }
    }
}

#[test]
fn ink_is_counted_where_it_is() {
    let mut screen = image::RgbImage::from_pixel(400, 100, image::Rgb([250, 250, 250]));
    for x in 0..100 {
        for y in 0..10 {
            screen.put_pixel(x, y, image::Rgb([20, 20, 20]));
            screen.put_pixel(300 + x, 50 + y, image::Rgb([40, 40, 40]));
        }
    }
    let ink = InkShare::of(&screen);
    assert!((ink.whole - 0.05).abs() < 1e-12, "{}", ink.whole);
    assert!((ink.content - 0.025).abs() < 1e-12, "{}", ink.content);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_reference_page_renders_every_route_offline_in_chromium() {
    let Some(chromium) = chromium() else {
        return;
    };
    let h = server("docs-offline", &[]).await;
    // The page itself names no other host.
    let page = docs_page(&h).await;
    assert!(
        !page.contains("http://") && !page.contains("https://"),
        "the page names another host"
    );
    let (proxy, proxied) = recording_proxy();
    let dir = TempDir::new("docs-chromium");
    let dom_path = dir.0.join("dom.html");
    let screenshot_path = dir.0.join("docs.png");
    run_chromium(
        &chromium,
        &dir,
        proxy,
        &["--dump-dom".to_string()],
        &h.url("/docs"),
        Some(&dom_path),
    )
    .await;
    // A second run for what a reader sees on opening the page: the first screen.
    run_chromium(
        &chromium,
        &dir,
        proxy,
        &[
            "--hide-scrollbars".to_string(),
            "--window-size=1280,900".to_string(),
            format!("--screenshot={}", screenshot_path.display()),
        ],
        &h.url("/docs"),
        None,
    )
    .await;
    let dom = std::fs::read_to_string(&dom_path).unwrap();
    let screen = image::open(&screenshot_path).unwrap().to_rgb8();
    let ink = InkShare::of(&screen);
    // Measured here (2026-12-22): the reference as it should be shows 2.4 % ink over the
    // whole screen and 1.8 % right of the sidebar; the loading skeleton that covered it
    // before showed 0.06 % and 0.006 %. The bounds sit between the two, well clear of both.
    assert!(
        ink.whole > 0.01 && ink.content > 0.005,
        "the /docs screenshot is all but blank ({:.4} % ink over the screen, {:.4} % right \
         of the sidebar): the reference did not render above the fold",
        100.0 * ink.whole,
        100.0 * ink.content
    );
    let text = rendered_text(&dom);
    // Scalar sets a path's segments in separate elements.
    let compact: String = text.split_whitespace().collect();
    let document: Value = serde_json::from_str(
        &quill_server::api::openapi::document(false)
            .to_json()
            .unwrap(),
    )
    .unwrap();
    let paths: Vec<&String> = document["paths"].as_object().unwrap().keys().collect();
    assert!(paths.len() >= 15, "{paths:?}");
    for path in paths {
        assert!(
            compact.contains(path.as_str()),
            "the rendered page does not show {path} ({} characters of text)",
            text.len()
        );
    }
    assert!(text.contains("Quill skill server"));
    let asked: Vec<String> = proxied
        .lock()
        .unwrap()
        .iter()
        .filter(|line| !browser_service(&requested_host(line)))
        .cloned()
        .collect();
    assert!(
        asked.is_empty(),
        "the page tried to reach other hosts: {asked:?}"
    );
    h.stop().await;
}

#[test]
fn proxied_request_lines_name_their_host() {
    assert_eq!(
        requested_host("GET http://cdn.jsdelivr.net/npm/x HTTP/1.1"),
        "cdn.jsdelivr.net"
    );
    assert_eq!(
        requested_host("CONNECT fonts.scalar.com:443 HTTP/1.1"),
        "fonts.scalar.com"
    );
    assert!(browser_service("update.googleapis.com"));
    assert!(!browser_service("cdn.jsdelivr.net"));
    assert!(!browser_service("notgoogle.com"));
    assert_eq!(
        rendered_text("<p>a <b>/v1</b>/x</p><script>var s='/hidden';</script><style>p{}</style>"),
        "a /v1/x"
    );
}
