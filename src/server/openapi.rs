//! The OpenAPI 3.1 document of the API, generated from the handlers' annotations and
//! committed as api/openapi.json (`latticeray openapi > api/openapi.json`; a test fails
//! when the two differ).

use utoipa::openapi::security::{HttpAuthScheme, HttpBuilder, SecurityRequirement, SecurityScheme};
use utoipa::{Modify, OpenApi};

use super::error::{ErrorBody, ErrorDetail};
use super::routes::*;
use super::scene_schema;
use super::store::JobStatus;
use super::views::{Health, JobList, JobView, VolumeList, VolumeView};

#[derive(OpenApi)]
#[openapi(
    info(
        title = "latticeray",
        description = "Ray casting of volumes on BCC and FCC lattices. Errors are \
                       {\"error\": {\"code\", \"message\"}}. With LATTICERAY_TOKEN set, every \
                       endpoint but /healthz, /readyz, /openapi.json and the page (/, \
                       /page.js, /page.css) needs \
                       `Authorization: Bearer <token>` (scheme in any case)."
    ),
    paths(
        upload_volume, list_volumes, create_synthetic, get_volume, delete_volume,
        submit_job, list_jobs, get_job, cancel_job,
        job_image, job_depth, job_normal, job_stats, job_animation,
        frame_image, frame_depth, frame_normal,
        healthz, readyz, openapi_document, metrics, page_index
    ),
    components(schemas(VolumeView, VolumeList, JobView, JobList, JobStatus, Health, ErrorBody, ErrorDetail)),
    modifiers(&BearerToken),
    tags(
        (name = "volumes", description = "Input volumes, content-addressed."),
        (name = "jobs", description = "Render jobs and their results."),
        (name = "system", description = "Health and metrics."),
        (name = "page", description = "The web page for people.")
    )
)]
struct ApiDoc;

/// The endpoints that answer without a token.
pub const PUBLIC_PATHS: [&str; 4] = ["/healthz", "/readyz", "/openapi.json", "/"];

/// The bearer token (on every operation but the public ones), and the scene and synthetic schemas (hand-built in `scene_schema`:
/// their types are the pipeline's, which knows nothing of OpenAPI) as the bodies of the
/// endpoints that take them.
struct BearerToken;

impl Modify for BearerToken {
    fn modify(&self, openapi: &mut utoipa::openapi::OpenApi) {
        if let Some(components) = openapi.components.as_mut() {
            components.add_security_scheme(
                "bearer",
                SecurityScheme::Http(HttpBuilder::new().scheme(HttpAuthScheme::Bearer).build()),
            );
            components
                .schemas
                .insert(scene_schema::SCENE.into(), scene_schema::scene().into());
            components.schemas.insert(
                scene_schema::SYNTHETIC.into(),
                scene_schema::synthetic().into(),
            );
        }
        let bearer = || vec![SecurityRequirement::new("bearer", Vec::<String>::new())];
        for (path, item) in openapi.paths.paths.iter_mut() {
            if PUBLIC_PATHS.contains(&path.as_str()) {
                continue;
            }
            for op in [
                &mut item.get,
                &mut item.post,
                &mut item.put,
                &mut item.delete,
                &mut item.patch,
            ]
            .into_iter()
            .flatten()
            {
                op.security = Some(bearer());
            }
        }
        for (path, schema) in [
            ("/v1/jobs", scene_schema::SCENE),
            ("/v1/volumes/synthetic", scene_schema::SYNTHETIC),
        ] {
            let body = openapi
                .paths
                .paths
                .get_mut(path)
                .and_then(|item| item.post.as_mut())
                .and_then(|op| op.request_body.as_mut());
            if let Some(body) = body {
                for content in body.content.values_mut() {
                    content.schema = Some(scene_schema::schema_ref(schema));
                }
            }
        }
    }
}

/// The document, pretty-printed with a final newline (as committed).
pub fn openapi_json() -> String {
    let mut doc = ApiDoc::openapi();
    // The crate's own version, so the file does not change with utoipa's.
    doc.info.version = env!("CARGO_PKG_VERSION").to_string();
    let mut text = doc
        .to_pretty_json()
        .unwrap_or_else(|e| format!("{{\"error\": \"{e}\"}}"));
    text.push('\n');
    text
}
