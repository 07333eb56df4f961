//! The database's schema as numbered migrations, applied at start in one transaction
//! under an advisory lock: nodes starting together apply each one once, and a node
//! finds the ones already applied and skips them.

use deadpool_postgres::Client;

/// The advisory lock's key: "lattice" in ASCII.
const LOCK: i64 = 0x006c_6174_7469_6365;

/// Versions in order; a version, once released, never changes (add a new one).
const MIGRATIONS: &[(i32, &str)] = &[(
    1,
    "CREATE TABLE volumes (
         seq        BIGSERIAL PRIMARY KEY,
         id         TEXT NOT NULL UNIQUE,
         dims       TEXT NOT NULL,
         spacing    TEXT NOT NULL,
         bytes      BIGINT NOT NULL,
         synthetic  TEXT,
         created_ms BIGINT NOT NULL,
         to_scanner TEXT
     );
     CREATE TABLE jobs (
         seq             BIGSERIAL PRIMARY KEY,
         id              TEXT NOT NULL UNIQUE,
         status          TEXT NOT NULL,
         scene           TEXT NOT NULL,
         error           TEXT,
         stats           TEXT,
         created_ms      BIGINT NOT NULL,
         idempotency_key TEXT UNIQUE,
         claims          INTEGER NOT NULL DEFAULT 0,
         node            TEXT,
         lease_until     TIMESTAMPTZ,
         progress        DOUBLE PRECISION NOT NULL DEFAULT 0
     );
     CREATE INDEX jobs_status ON jobs (status, seq);
     CREATE TABLE readiness (
         node  TEXT PRIMARY KEY,
         at_ms BIGINT NOT NULL
     );",
)];

/// Applies the migrations not yet applied; returns how many this call applied.
pub async fn migrate(client: &mut Client) -> Result<usize, tokio_postgres::Error> {
    let tx = client.transaction().await?;
    tx.execute("SELECT pg_advisory_xact_lock($1)", &[&LOCK])
        .await?;
    tx.batch_execute(
        "CREATE TABLE IF NOT EXISTS latticeray_migrations (
             version    INTEGER PRIMARY KEY,
             applied_ms BIGINT NOT NULL
         )",
    )
    .await?;
    let applied: Vec<i32> = tx
        .query("SELECT version FROM latticeray_migrations", &[])
        .await?
        .iter()
        .map(|row| row.get(0))
        .collect();
    let mut count = 0;
    for (version, sql) in MIGRATIONS {
        if applied.contains(version) {
            continue;
        }
        tx.batch_execute(sql).await?;
        tx.execute(
            "INSERT INTO latticeray_migrations (version, applied_ms) VALUES ($1, $2)",
            &[version, &crate::server::ids::now_ms()],
        )
        .await?;
        count += 1;
    }
    tx.commit().await?;
    Ok(count)
}
