//! The test PostgreSQL that `.ci/run` installs and `scripts/postgres-test-cluster.sh` starts:
//! where it is, and a fresh database on it for each test.

/// The admin URL of the test PostgreSQL (`QUILL_TEST_POSTGRES`, started by
/// `scripts/postgres-test-cluster.sh`). Under CI its absence fails the test; elsewhere the
/// test says so and returns.
pub fn postgres_admin_url() -> Option<String> {
    match std::env::var("QUILL_TEST_POSTGRES") {
        Ok(url) => Some(url),
        Err(_) if std::env::var("CI").is_ok() => {
            panic!("CI must provide QUILL_TEST_POSTGRES (see scripts/postgres-test-cluster.sh)")
        }
        Err(_) => {
            eprintln!(
                "QUILL_TEST_POSTGRES is not set: start scripts/postgres-test-cluster.sh to run this test"
            );
            None
        }
    }
}

/// A fresh database on the test PostgreSQL, when there is one (see
/// [`postgres_admin_url`]); returns its URL.
pub async fn fresh_postgres() -> Option<String> {
    let admin = postgres_admin_url()?;
    Some(fresh_postgres_database(&admin).await)
}

/// A fresh database on the test server; returns its URL.
pub async fn fresh_postgres_database(admin: &str) -> String {
    sqlx::any::install_default_drivers();
    let name = format!("quill_test_{}", uuid::Uuid::new_v4().simple());
    let pool = sqlx::AnyPool::connect(admin)
        .await
        .expect("connect to the test PostgreSQL");
    sqlx::query(sqlx::AssertSqlSafe(format!("CREATE DATABASE {name}")))
        .execute(&pool)
        .await
        .expect("create database");
    pool.close().await;
    let base = admin.rsplit_once('/').map_or(admin, |(b, _)| b);
    format!("{base}/{name}")
}
