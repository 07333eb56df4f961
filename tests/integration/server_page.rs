//! The page's files at `/`, `/page.js` and `/page.css` (served without a token, with their
//! content types, nothing they load from elsewhere) and the lists it shows: `GET /v1/volumes`
//! (oldest first, behind the token like every API call) and each job's scene.

use serde_json::json;

use crate::support::server::*;

#[test]
fn the_page_and_its_files_are_served_without_a_token() {
    let server = TestServer::start("page-files", |c| c.token = Some("s3cret".into()));
    let html = get(server.addr, "/");
    assert_eq!(html.status, 200);
    assert_eq!(
        html.header("content-type"),
        Some("text/html; charset=utf-8")
    );
    let text = String::from_utf8_lossy(&html.body).to_string();
    assert!(text.contains(r#"<script src="/page.js""#), "{text}");
    assert!(text.contains(r#"<link rel="stylesheet" href="/page.css">"#));
    for (path, content_type, marker) in [
        (
            "/page.js",
            "text/javascript; charset=utf-8",
            "sessionStorage",
        ),
        ("/page.css", "text/css; charset=utf-8", "#viewer-image"),
    ] {
        let r = get(server.addr, path);
        assert_eq!(r.status, 200, "{path}");
        assert_eq!(r.header("content-type"), Some(content_type), "{path}");
        assert!(String::from_utf8_lossy(&r.body).contains(marker), "{path}");
    }
    // Everything the page loads is its own: no other origin.
    for body in [
        text,
        String::from_utf8_lossy(&get(server.addr, "/page.js").body).to_string(),
    ] {
        assert!(!body.contains("http://") && !body.contains("https://"));
    }
    assert_eq!(get(server.addr, "/v1/volumes").status, 401);
}

#[test]
fn volumes_are_listed_oldest_first_and_jobs_carry_their_scene() {
    let server = TestServer::start("page-lists", |_| {});
    let addr = server.addr;
    assert_eq!(get(addr, "/v1/volumes").json(), json!({"volumes": []}));
    let mut ids = Vec::new();
    for size in [12, 16] {
        let body = json!({"kind": "sphere", "size": [size, size, size], "radius": 4.0});
        let r = post_json(addr, "/v1/volumes/synthetic", &body);
        assert_eq!(r.status, 201, "{}", String::from_utf8_lossy(&r.body));
        ids.push(r.json()["id"].as_str().expect("id").to_string());
        // created_ms orders the list: let the clock move.
        std::thread::sleep(std::time::Duration::from_millis(5));
    }
    let listed = get(addr, "/v1/volumes").json();
    let volumes = listed["volumes"].as_array().expect("volumes");
    let got: Vec<&str> = volumes.iter().filter_map(|v| v["id"].as_str()).collect();
    assert_eq!(got, ids);
    assert_eq!(volumes[1]["dims"], json!([16, 16, 16]));
    assert_eq!(
        volumes[1],
        get(addr, &format!("/v1/volumes/{}", ids[1])).json()
    );

    let given = scene(json!(ids[0]), [40.0, 5.0, 5.0], 8, 8);
    let id = submit(addr, &given);
    let accepted = get(addr, &format!("/v1/jobs/{id}")).json()["scene"].clone();
    assert_eq!(accepted["volume"], json!(ids[0]));
    assert_eq!(accepted["camera"]["eye"], json!([40.0, 5.0, 5.0]));
    assert_eq!(get(addr, "/v1/jobs").json()["jobs"][0]["scene"], accepted);
    // The page submits a job's scene again with another camera: it must be a valid scene.
    let mut turned = accepted.clone();
    turned["camera"]["eye"] = json!([5.0, 40.0, 5.0]);
    let next = submit(addr, &turned);
    for job in [id, next] {
        assert_eq!(wait_finished(addr, &job)["status"], "succeeded");
    }
}
