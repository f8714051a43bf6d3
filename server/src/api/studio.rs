//! Quill Studio, the page at `/` (and `/skills/{id}`, so that a skill can be bookmarked):
//! teach a skill by drawing on a sheet, see what was learned over the demonstrations, and
//! send it to a robot. Its three files (`server/assets/studio/`) are embedded in the binary
//! and load nothing from another host; the page talks to the server through the public
//! HTTP API only, as any other client does.

use axum::http::{HeaderValue, header};
use axum::response::{IntoResponse, Response};

/// The page.
static INDEX: &str = include_str!("../../assets/studio/index.html");
/// Its script (an ES module, no library).
static SCRIPT: &str = include_str!("../../assets/studio/studio.js");
/// Its styles (system fonts only).
static STYLES: &str = include_str!("../../assets/studio/studio.css");

/// Where the page loads its script from.
pub const SCRIPT_PATH: &str = "/studio/studio.js";
/// Where the page loads its styles from.
pub const STYLES_PATH: &str = "/studio/studio.css";

/// Only this server, and no inline script or style: the page needs neither. `blob:` for
/// the downloads the page builds from API responses.
const CONTENT_SECURITY_POLICY: &str = "default-src 'self'; script-src 'self'; \
     style-src 'self'; img-src 'self' data: blob:; font-src 'self'; connect-src 'self'; \
     frame-ancestors 'none'; base-uri 'none'; form-action 'self'";

fn asset(content_type: &'static str, body: &'static str) -> Response {
    (
        [
            (header::CONTENT_TYPE, HeaderValue::from_static(content_type)),
            (
                header::CONTENT_SECURITY_POLICY,
                HeaderValue::from_static(CONTENT_SECURITY_POLICY),
            ),
            (
                header::X_CONTENT_TYPE_OPTIONS,
                HeaderValue::from_static("nosniff"),
            ),
            // The files change only with the binary; a reload after an upgrade fetches them.
            (header::CACHE_CONTROL, HeaderValue::from_static("no-cache")),
        ],
        body,
    )
        .into_response()
}

/// The page, for `/` and `/skills/{id}` alike (the script reads the address).
pub async fn page() -> Response {
    asset("text/html; charset=utf-8", INDEX)
}

/// The script.
pub async fn script() -> Response {
    asset("text/javascript; charset=utf-8", SCRIPT)
}

/// The styles.
pub async fn styles() -> Response {
    asset("text/css; charset=utf-8", STYLES)
}

/// The bytes the page weighs, uncompressed: the page, its script and its styles.
pub fn weight_bytes() -> usize {
    INDEX.len() + SCRIPT.len() + STYLES.len()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_page_names_no_other_host_and_loads_its_own_files() {
        for text in [INDEX, SCRIPT, STYLES] {
            assert!(!text.contains("http://") || text.contains("http://www.w3.org/2000/svg"));
            assert!(!text.contains("https://"));
        }
        assert!(INDEX.contains(SCRIPT_PATH) && INDEX.contains(STYLES_PATH));
        // The controls the tests and screen readers find by name.
        for name in [
            r#"aria-label="sheet""#,
            ">Finish demo<",
            ">Learn<",
            ">Send to robot<",
        ] {
            assert!(INDEX.contains(name), "{name}");
        }
        assert!(weight_bytes() < 100_000, "{} bytes", weight_bytes());
    }
}
