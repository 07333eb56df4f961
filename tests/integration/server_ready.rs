//! `/readyz` probes the store and the data directory for real; `/healthz` stays liveness.

use std::time::Duration;

use crate::support::server::*;

#[test]
fn server_readyz_fails_while_the_data_directory_cannot_be_written() {
    let server = TestServer::start("readyz", |_| {});
    let addr = server.addr;
    let r = get(addr, "/readyz");
    assert_eq!(r.status, 200, "{}", String::from_utf8_lossy(&r.body));
    assert_eq!(r.json()["status"], "ready");
    // A file where the blob directory was: nothing can be written there, root or not.
    let blobs = server.dir.join("blobs");
    let aside = server.dir.join("blobs-aside");
    std::fs::rename(&blobs, &aside).expect("move blobs");
    std::fs::write(&blobs, b"not a directory").expect("file");
    std::thread::sleep(Duration::from_millis(1100));
    let r = get(addr, "/readyz");
    assert_eq!(r.status, 503, "{}", String::from_utf8_lossy(&r.body));
    assert_eq!(r.error_code(), "not_ready");
    assert!(r.message().contains("blob"), "{}", r.message());
    assert!(
        !r.message().contains(&server.dir.display().to_string()),
        "{}",
        r.message()
    );
    assert_eq!(get(addr, "/healthz").status, 200);
    std::fs::remove_file(&blobs).expect("rm");
    std::fs::rename(&aside, &blobs).expect("restore");
    std::thread::sleep(Duration::from_millis(1100));
    assert_eq!(get(addr, "/readyz").status, 200);
}
