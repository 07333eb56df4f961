//! The web page for people (CONTRACT.md "HTTP", `GET /`): static HTML, CSS and JS built
//! into the binary, served without a token; the API calls the page makes carry one.

use axum::http::header;
use axum::response::IntoResponse;

const INDEX_HTML: &str = include_str!("../page/index.html");
const PAGE_JS: &str = include_str!("../page/page.js");
const PAGE_CSS: &str = include_str!("../page/page.css");

/// Revalidated on every load, so a new binary never pairs its page with an old script.
const CACHE_CONTROL: &str = "no-cache";

fn file(content_type: &'static str, text: &'static str) -> impl IntoResponse {
    (
        [
            (header::CONTENT_TYPE, content_type),
            (header::CACHE_CONTROL, CACHE_CONTROL),
        ],
        text,
    )
}

/// The page: volumes and jobs with their status, progress and images, an upload form
/// and a job form. Answers without a token; it asks for one when the API needs it.
#[utoipa::path(get, path = "/", tag = "page",
    responses((status = 200, description = "The HTML page (its script at /page.js, its \
                                            style at /page.css).", body = String,
        content_type = "text/html")))]
pub async fn page_index() -> impl IntoResponse {
    file("text/html; charset=utf-8", INDEX_HTML)
}

pub async fn page_script() -> impl IntoResponse {
    file("text/javascript; charset=utf-8", PAGE_JS)
}

pub async fn page_style() -> impl IntoResponse {
    file("text/css; charset=utf-8", PAGE_CSS)
}
