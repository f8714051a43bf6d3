//! The API reference page at `/docs`: Scalar's standalone bundle, vendored from the npm
//! registry (`server/assets/scalar/`, MIT) and embedded in the binary, rendering this
//! server's own OpenAPI document. Nothing is loaded from another host, so the page works on
//! an air-gapped robot cell; the page's Content-Security-Policy makes the browser refuse
//! any other host too.

use std::io::Read;

use axum::http::{HeaderMap, HeaderValue, header};
use axum::response::{IntoResponse, Response};

/// Scalar's `standalone.js`, gzipped (see `server/assets/scalar/README.md`).
static SCALAR_GZIP: &[u8] = include_bytes!("../../assets/scalar/standalone.js.gz");

/// Where the page loads the bundle from (this server).
pub const SCRIPT_PATH: &str = "/docs/scalar.js";

/// Only this server: scripts, styles, fonts, images and requests alike. Inline scripts and
/// styles are allowed because the page starts Scalar inline and Scalar injects its styles.
const CONTENT_SECURITY_POLICY: &str = "default-src 'self'; script-src 'self' 'unsafe-inline'; \
     style-src 'self' 'unsafe-inline'; img-src 'self' data:; font-src 'self' data:; \
     connect-src 'self'; frame-ancestors 'none'";

/// The document and the page built from it, once per server.
#[derive(Debug)]
pub struct ApiReference {
    /// The OpenAPI document, as served at `/openapi.json`.
    pub document: String,
    /// The `/docs` page with the document embedded.
    pub page: String,
}

impl ApiReference {
    /// The reference for `document`.
    pub fn new(document: &utoipa::openapi::OpenApi) -> Self {
        let document = serde_json::to_string(document).unwrap_or_else(|_| "{}".into());
        // `<` escaped as JSON allows, so that no `</script>` in a description ends the block.
        let embedded = document.replace('<', "\\u003c");
        // The mount point is not `#api-reference`: the bundle mounts an empty reference of
        // its own on any element of that id when it loads, which then covers the page with
        // its loading skeleton ("Document  not found in configList") and pushes this one
        // below the fold. The empty icon spares the browser a request for /favicon.ico.
        let page = format!(
            r#"<!doctype html>
<html lang="en">
<head>
<meta charset="utf-8">
<meta name="viewport" content="width=device-width, initial-scale=1">
<link rel="icon" href="data:,">
<title>Quill skill server: API reference</title>
</head>
<body>
<div id="quill-api-reference"></div>
<script id="api-document" type="application/json">{embedded}</script>
<script src="{SCRIPT_PATH}"></script>
<script>
Scalar.createApiReference('#quill-api-reference', {{
  content: JSON.parse(document.getElementById('api-document').textContent),
  // Everything that would reach another host is off: web fonts, telemetry, the hosted
  // AI agent and MCP, the developer tools' deploy and SDK links.
  withDefaultFonts: false,
  telemetry: false,
  agent: {{ disabled: true }},
  mcp: {{ disabled: true }},
  showDeveloperTools: 'never',
  hideClientButton: true,
  // Every route visible at once, as a reference page should be (the API is small).
  defaultOpenAllTags: true,
}});
</script>
</body>
</html>
"#
        );
        ApiReference { document, page }
    }

    /// The `/docs` page.
    pub fn page_response(&self) -> Response {
        (
            [
                (
                    header::CONTENT_TYPE,
                    HeaderValue::from_static("text/html; charset=utf-8"),
                ),
                (
                    header::CONTENT_SECURITY_POLICY,
                    HeaderValue::from_static(CONTENT_SECURITY_POLICY),
                ),
            ],
            self.page.clone(),
        )
            .into_response()
    }
}

/// The bundle: gzipped as stored when the client accepts gzip (every browser does), else
/// inflated here.
pub fn script_response(request: &HeaderMap) -> Response {
    let accepts_gzip = request
        .get_all(header::ACCEPT_ENCODING)
        .iter()
        .filter_map(|v| v.to_str().ok())
        .flat_map(|v| v.split(','))
        .any(|coding| coding.trim().split(';').next() == Some("gzip"));
    let script_type = (
        header::CONTENT_TYPE,
        HeaderValue::from_static("text/javascript; charset=utf-8"),
    );
    // The bundle changes only with the binary.
    let cache = (
        header::CACHE_CONTROL,
        HeaderValue::from_static("public, max-age=86400"),
    );
    if accepts_gzip {
        return (
            [
                script_type,
                cache,
                (header::CONTENT_ENCODING, HeaderValue::from_static("gzip")),
                (header::VARY, HeaderValue::from_static("accept-encoding")),
            ],
            SCALAR_GZIP,
        )
            .into_response();
    }
    let mut plain = Vec::new();
    match flate2::read::GzDecoder::new(SCALAR_GZIP).read_to_end(&mut plain) {
        Ok(_) => (
            [
                script_type,
                cache,
                (header::VARY, HeaderValue::from_static("accept-encoding")),
            ],
            plain,
        )
            .into_response(),
        Err(e) => crate::problem::ApiError::new(
            axum::http::StatusCode::INTERNAL_SERVER_ERROR,
            format!("the embedded API reference script is unreadable: {e}"),
        )
        .into_response(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_embedded_bundle_inflates_to_scalar() {
        let mut plain = String::new();
        flate2::read::GzDecoder::new(SCALAR_GZIP)
            .read_to_string(&mut plain)
            .unwrap_or_default();
        assert!(plain.len() > 1_000_000, "{} bytes", plain.len());
        assert!(plain.contains("createApiReference"));
    }

    #[test]
    fn the_page_loads_scripts_from_this_server_only_and_cannot_be_closed_early() {
        let mut document = utoipa::openapi::OpenApi::default();
        document.info.description = Some("</script><script>alert(1)</script>".into());
        let reference = ApiReference::new(&document);
        assert!(!reference.page.contains("</script><script>alert"));
        assert!(reference.page.contains(r#"<script src="/docs/scalar.js">"#));
        // The bundle's own auto-mount takes `#api-reference` (see `ApiReference::new`).
        assert!(!reference.page.contains(r#"id="api-reference""#));
        assert!(
            reference
                .page
                .contains("createApiReference('#quill-api-reference'")
        );
        assert!(!reference.page.contains("http://") && !reference.page.contains("https://"));
        let parsed: serde_json::Value =
            serde_json::from_str(&reference.document).unwrap_or_default();
        assert_eq!(
            parsed["info"]["description"],
            "</script><script>alert(1)</script>"
        );
    }
}
