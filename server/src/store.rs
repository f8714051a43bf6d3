//! Durable storage of skills, demonstrations, learning jobs and learned models: one schema and
//! one code path over SQLite (the embedded default: WAL, `synchronous=FULL`) and PostgreSQL
//! (several server processes sharing one store and one job queue), through sqlx's `Any`
//! driver. Queries are plain strings (no compile-time checking, so no database at build time);
//! placeholders are `$1, $2, ...` in order of first use, which both engines accept.

use std::time::{SystemTime, UNIX_EPOCH};

use sqlx::any::{AnyPoolOptions, AnyRow};
use sqlx::{AnyPool, Row};
use thiserror::Error;

/// A storage failure.
#[derive(Debug, Error)]
pub enum StoreError {
    /// The database refused or failed an operation.
    #[error("database: {0}")]
    Database(#[from] sqlx::Error),
    /// The URL names no supported engine.
    #[error("unsupported database URL `{0}`: use sqlite://PATH or postgres://...")]
    UnsupportedUrl(String),
}

/// Which engine is behind the pool.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Backend {
    /// Embedded SQLite file.
    Sqlite,
    /// PostgreSQL server.
    Postgres,
}

/// Milliseconds since the Unix epoch.
pub fn now_ms() -> i64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map_or(0, |d| d.as_millis() as i64)
}

/// A fresh identifier.
pub fn new_id() -> String {
    uuid::Uuid::new_v4().simple().to_string()
}

/// A skill as stored.
#[derive(Debug, Clone, PartialEq)]
pub struct SkillRecord {
    /// Identifier.
    pub id: String,
    /// Human name (e.g. "永").
    pub name: String,
    /// The character (or short label) the skill writes, if given.
    pub glyph: Option<String>,
    /// The skill's learning settings (a complete `LearnConfig` as JSON).
    pub config: serde_json::Value,
    /// Creation time (ms since the epoch).
    pub created_at: i64,
}

/// A demonstration as listed.
#[derive(Debug, Clone, PartialEq)]
pub struct DemoRecord {
    /// Identifier.
    pub id: String,
    /// Number of strokes.
    pub strokes: i64,
    /// Number of samples.
    pub samples: i64,
    /// Upload time (ms since the epoch).
    pub created_at: i64,
}

/// Where a job is in its life (the wire contract's).
pub use quill_wire::JobState;

/// A learning job as stored.
#[derive(Debug, Clone, PartialEq)]
pub struct JobRecord {
    /// Identifier.
    pub id: String,
    /// The skill it learns.
    pub skill: String,
    /// Where it is in its life: `queued`, `running`, `succeeded`, `failed` or `cancelled`.
    pub state: JobState,
    /// The complete learning settings of this job.
    pub config: serde_json::Value,
    /// Latest progress (stage, EM iteration, log-likelihood, ...).
    pub progress: serde_json::Value,
    /// Why it failed or was cancelled.
    pub error: Option<String>,
    /// How many times a worker has started it.
    pub attempts: i64,
    /// Submission time (ms since the epoch).
    pub created_at: i64,
    /// Last start (ms since the epoch).
    pub started_at: Option<i64>,
    /// End (ms since the epoch).
    pub finished_at: Option<i64>,
    /// The model it produced.
    pub model: Option<String>,
}

impl JobRecord {
    /// The progress the job last stored, read back as the API types it. The server wrote it
    /// (a progress event, or the final state with its selection or problem), so it reads
    /// back; a row from an older server shows none.
    pub fn stored_progress(&self) -> quill_wire::JobProgress {
        serde_json::from_value(self.progress.clone()).unwrap_or_default()
    }
}

/// `From<row>` for the API type that shows it: the fields named are moved over as they are,
/// those given with a function are read from the row by it.
macro_rules! shown_as {
    ($row:ty => $api:ty { $($field:ident),* $(; $($read:ident: $by:path),*)? }) => {
        impl From<$row> for $api {
            fn from(row: $row) -> Self {
                Self {
                    $($($read: $by(&row),)*)?
                    $($field: row.$field),*
                }
            }
        }
    };
}

shown_as!(SkillRecord => quill_wire::api::Skill { id, name, glyph, config, created_at });
shown_as!(DemoRecord => quill_wire::api::DemoSummary { id, strokes, samples, created_at });
shown_as!(JobRecord => quill_wire::api::Job {
    id, skill, state, config, error, attempts, created_at, started_at, finished_at, model;
    progress: JobRecord::stored_progress
});

impl JobRecord {
    /// Whether the job has ended.
    pub fn is_final(&self) -> bool {
        self.state.is_final()
    }
}

/// Schema migrations, applied in order once each. Types are chosen to mean the same on both
/// engines (BIGINT is SQLite's INTEGER).
const MIGRATIONS: &[&str] = &[
    "CREATE TABLE skills (id TEXT PRIMARY KEY, name TEXT NOT NULL, config TEXT NOT NULL, created_at BIGINT NOT NULL)",
    "CREATE TABLE demos (id TEXT PRIMARY KEY, skill_id TEXT NOT NULL, body TEXT NOT NULL, strokes BIGINT NOT NULL, samples BIGINT NOT NULL, created_at BIGINT NOT NULL, position BIGINT NOT NULL)",
    "CREATE INDEX demos_by_skill ON demos (skill_id, position)",
    "CREATE TABLE jobs (id TEXT PRIMARY KEY, skill_id TEXT NOT NULL, state TEXT NOT NULL, config TEXT NOT NULL, progress TEXT NOT NULL, error TEXT, attempts BIGINT NOT NULL, owner TEXT, locked_until BIGINT, cancel_requested BIGINT NOT NULL, created_at BIGINT NOT NULL, started_at BIGINT, finished_at BIGINT, model_id TEXT)",
    "CREATE INDEX jobs_by_state ON jobs (state, created_at)",
    "CREATE TABLE models (id TEXT PRIMARY KEY, skill_id TEXT NOT NULL, job_id TEXT NOT NULL, body TEXT NOT NULL, created_at BIGINT NOT NULL)",
    "CREATE INDEX models_by_skill ON models (skill_id, created_at)",
    "ALTER TABLE skills ADD COLUMN glyph TEXT",
];

const JOB_COLUMNS: &str = "id, skill_id, state, config, progress, error, attempts, created_at, started_at, finished_at, model_id";

/// The store.
#[derive(Debug, Clone)]
pub struct Store {
    pool: AnyPool,
    backend: Backend,
}

fn json(text: &str) -> serde_json::Value {
    serde_json::from_str(text).unwrap_or(serde_json::Value::Null)
}

fn demo_from_row(row: &AnyRow) -> Result<DemoRecord, sqlx::Error> {
    Ok(DemoRecord {
        id: row.try_get("id")?,
        strokes: row.try_get("strokes")?,
        samples: row.try_get("samples")?,
        created_at: row.try_get("created_at")?,
    })
}

fn job_from_row(row: &AnyRow) -> Result<JobRecord, sqlx::Error> {
    Ok(JobRecord {
        id: row.try_get("id")?,
        skill: row.try_get("skill_id")?,
        state: {
            let name: String = row.try_get("state")?;
            JobState::from_name(&name).ok_or_else(|| {
                sqlx::Error::Decode(format!("job state `{name}` is not a known state").into())
            })?
        },
        config: json(&row.try_get::<String, _>("config")?),
        progress: json(&row.try_get::<String, _>("progress")?),
        error: row.try_get("error")?,
        attempts: row.try_get("attempts")?,
        created_at: row.try_get("created_at")?,
        started_at: row.try_get("started_at")?,
        finished_at: row.try_get("finished_at")?,
        model: row.try_get("model_id")?,
    })
}

impl Store {
    /// Opens (creating if needed) the database at `url` and applies the migrations.
    pub async fn open(url: &str) -> Result<Store, StoreError> {
        sqlx::any::install_default_drivers();
        let backend = if url.starts_with("sqlite:") {
            Backend::Sqlite
        } else if url.starts_with("postgres:") || url.starts_with("postgresql:") {
            Backend::Postgres
        } else {
            return Err(StoreError::UnsupportedUrl(url.to_string()));
        };
        let url = if backend == Backend::Sqlite && !url.contains("mode=") {
            format!("{url}{}mode=rwc", if url.contains('?') { '&' } else { '?' })
        } else {
            url.to_string()
        };
        let pool = AnyPoolOptions::new()
            .max_connections(if backend == Backend::Sqlite { 4 } else { 8 })
            .after_connect(move |conn, _| {
                Box::pin(async move {
                    if backend == Backend::Sqlite {
                        // Every commit reaches the disk before it is acknowledged.
                        sqlx::query("PRAGMA synchronous = FULL")
                            .execute(&mut *conn)
                            .await?;
                    }
                    Ok(())
                })
            })
            .connect(&url)
            .await?;
        if backend == Backend::Sqlite {
            sqlx::query("PRAGMA journal_mode = WAL")
                .execute(&pool)
                .await?;
        }
        let store = Store { pool, backend };
        store.migrate().await?;
        Ok(store)
    }

    /// A transaction that will write. SQLite's default (deferred) transaction starts as a
    /// reader and fails at once with "database is locked" when it later needs the write lock
    /// another connection holds, without waiting (waiting could deadlock). `BEGIN IMMEDIATE`
    /// takes the write lock first, so concurrent writers queue behind the busy timeout
    /// instead; the soak found this (docs/reliability.md).
    async fn begin_write(&self) -> Result<sqlx::Transaction<'static, sqlx::Any>, StoreError> {
        Ok(match self.backend {
            Backend::Sqlite => self.pool.begin_with("BEGIN IMMEDIATE").await?,
            Backend::Postgres => self.pool.begin().await?,
        })
    }

    /// The engine.
    pub fn backend(&self) -> Backend {
        self.backend
    }

    async fn migrate(&self) -> Result<(), StoreError> {
        sqlx::query("CREATE TABLE IF NOT EXISTS quill_schema (version BIGINT NOT NULL)")
            .execute(&self.pool)
            .await?;
        let mut tx = self.begin_write().await?;
        if self.backend == Backend::Postgres {
            // Two servers starting at once must not both migrate.
            sqlx::query("LOCK TABLE quill_schema IN EXCLUSIVE MODE")
                .execute(&mut *tx)
                .await?;
        }
        let version: Option<i64> = sqlx::query("SELECT MAX(version) AS v FROM quill_schema")
            .fetch_one(&mut *tx)
            .await?
            .try_get("v")?;
        let version = version.unwrap_or(0) as usize;
        for (i, statement) in MIGRATIONS.iter().enumerate().skip(version) {
            sqlx::query(*statement).execute(&mut *tx).await?;
            sqlx::query("INSERT INTO quill_schema (version) VALUES ($1)")
                .bind(i as i64 + 1)
                .execute(&mut *tx)
                .await?;
        }
        tx.commit().await?;
        Ok(())
    }

    /// Whether the database answers.
    pub async fn ping(&self) -> bool {
        sqlx::query("SELECT 1").execute(&self.pool).await.is_ok()
    }

    /// Creates a skill with its checked learning settings.
    pub async fn create_skill(
        &self,
        name: &str,
        glyph: Option<&str>,
        config: &lfd::CheckedConfig,
    ) -> Result<SkillRecord, StoreError> {
        let config = config.to_value();
        let record = SkillRecord {
            id: new_id(),
            name: name.to_string(),
            glyph: glyph.map(str::to_string),
            config: config.clone(),
            created_at: now_ms(),
        };
        sqlx::query(
            "INSERT INTO skills (id, name, glyph, config, created_at) VALUES ($1, $2, $3, $4, $5)",
        )
        .bind(&record.id)
        .bind(&record.name)
        .bind(record.glyph.clone())
        .bind(config.to_string())
        .bind(record.created_at)
        .execute(&self.pool)
        .await?;
        Ok(record)
    }

    fn skill_from_row(row: &AnyRow) -> Result<SkillRecord, sqlx::Error> {
        Ok(SkillRecord {
            id: row.try_get("id")?,
            name: row.try_get("name")?,
            glyph: row.try_get("glyph")?,
            config: json(&row.try_get::<String, _>("config")?),
            created_at: row.try_get("created_at")?,
        })
    }

    /// Every skill, oldest first.
    pub async fn list_skills(&self) -> Result<Vec<SkillRecord>, StoreError> {
        let rows = sqlx::query(
            "SELECT id, name, glyph, config, created_at FROM skills ORDER BY created_at, id",
        )
        .fetch_all(&self.pool)
        .await?;
        Ok(rows
            .iter()
            .map(Self::skill_from_row)
            .collect::<Result<_, _>>()?)
    }

    /// One skill.
    pub async fn get_skill(&self, id: &str) -> Result<Option<SkillRecord>, StoreError> {
        let row =
            sqlx::query("SELECT id, name, glyph, config, created_at FROM skills WHERE id = $1")
                .bind(id)
                .fetch_optional(&self.pool)
                .await?;
        Ok(row.as_ref().map(Self::skill_from_row).transpose()?)
    }

    /// Sets (or, with `None`, clears) the glyph a skill writes; the skill as it now is, or
    /// `None` if there is no such skill.
    pub async fn set_skill_glyph(
        &self,
        id: &str,
        glyph: Option<&str>,
    ) -> Result<Option<SkillRecord>, StoreError> {
        let updated = sqlx::query("UPDATE skills SET glyph = $1 WHERE id = $2")
            .bind(glyph.map(str::to_string))
            .bind(id)
            .execute(&self.pool)
            .await?
            .rows_affected();
        if updated == 0 {
            return Ok(None);
        }
        self.get_skill(id).await
    }

    /// The skill that writes `glyph` with the most recently learned model, if any skill that
    /// writes it has one: the one a writing uses unless the request names another.
    pub async fn latest_learned_skill_with_glyph(
        &self,
        glyph: &str,
    ) -> Result<Option<String>, StoreError> {
        self.text_by_key(
            "SELECT models.skill_id FROM models JOIN skills ON skills.id = models.skill_id \
             WHERE skills.glyph = $1 ORDER BY models.created_at DESC, models.id DESC LIMIT 1",
            glyph,
        )
        .await
    }

    /// Deletes a skill with its demonstrations, jobs and models; false if there was none.
    pub async fn delete_skill(&self, id: &str) -> Result<bool, StoreError> {
        let mut tx = self.begin_write().await?;
        for sql in [
            "DELETE FROM demos WHERE skill_id = $1",
            "DELETE FROM models WHERE skill_id = $1",
            "DELETE FROM jobs WHERE skill_id = $1",
        ] {
            sqlx::query(sql).bind(id).execute(&mut *tx).await?;
        }
        let deleted = sqlx::query("DELETE FROM skills WHERE id = $1")
            .bind(id)
            .execute(&mut *tx)
            .await?
            .rows_affected();
        tx.commit().await?;
        Ok(deleted > 0)
    }

    /// Stores demonstrations (validated JSON bodies with their stroke and sample counts) in
    /// one transaction; returns their ids in order.
    pub async fn add_demos(
        &self,
        skill: &str,
        demos: &[(String, usize, usize)],
    ) -> Result<Vec<String>, StoreError> {
        let mut tx = self.begin_write().await?;
        let next: Option<i64> =
            sqlx::query("SELECT MAX(position) AS p FROM demos WHERE skill_id = $1")
                .bind(skill)
                .fetch_one(&mut *tx)
                .await?
                .try_get("p")?;
        let mut ids = Vec::with_capacity(demos.len());
        let now = now_ms();
        for (position, (body, strokes, samples)) in (next.unwrap_or(-1) + 1..).zip(demos) {
            let id = new_id();
            sqlx::query("INSERT INTO demos (id, skill_id, body, strokes, samples, created_at, position) VALUES ($1, $2, $3, $4, $5, $6, $7)")
                .bind(&id)
                .bind(skill)
                .bind(body)
                .bind(*strokes as i64)
                .bind(*samples as i64)
                .bind(now)
                .bind(position)
                .execute(&mut *tx)
                .await?;
            ids.push(id);
        }
        tx.commit().await?;
        Ok(ids)
    }

    /// The demonstrations of a skill, in upload order.
    pub async fn list_demos(&self, skill: &str) -> Result<Vec<DemoRecord>, StoreError> {
        let rows = sqlx::query("SELECT id, strokes, samples, created_at FROM demos WHERE skill_id = $1 ORDER BY position")
            .bind(skill)
            .fetch_all(&self.pool)
            .await?;
        Ok(rows.iter().map(demo_from_row).collect::<Result<_, _>>()?)
    }

    /// The demonstration bodies of a skill, in upload order.
    pub async fn demo_bodies(&self, skill: &str) -> Result<Vec<String>, StoreError> {
        let rows = sqlx::query("SELECT body FROM demos WHERE skill_id = $1 ORDER BY position")
            .bind(skill)
            .fetch_all(&self.pool)
            .await?;
        Ok(rows
            .iter()
            .map(|r| r.try_get("body"))
            .collect::<Result<_, sqlx::Error>>()?)
    }

    /// One stored demonstration body (`{"strokes": [...]}`), if the skill has it.
    pub async fn demo_body(&self, skill: &str, demo: &str) -> Result<Option<String>, StoreError> {
        let row = sqlx::query("SELECT body FROM demos WHERE id = $1 AND skill_id = $2")
            .bind(demo)
            .bind(skill)
            .fetch_optional(&self.pool)
            .await?;
        Ok(row.map(|r| r.try_get("body")).transpose()?)
    }

    /// Deletes one demonstration; false if the skill has no such demo.
    pub async fn delete_demo(&self, skill: &str, demo: &str) -> Result<bool, StoreError> {
        let n = sqlx::query("DELETE FROM demos WHERE id = $1 AND skill_id = $2")
            .bind(demo)
            .bind(skill)
            .execute(&self.pool)
            .await?
            .rows_affected();
        Ok(n > 0)
    }

    /// Queues a learning job unless `max_queued` jobs already wait; `None` then. The count
    /// and the insert are one statement, so on SQLite (one writer at a time) the bound is
    /// exact; servers sharing PostgreSQL can pass it by the few submissions that race.
    pub async fn create_job(
        &self,
        skill: &str,
        config: &lfd::CheckedConfig,
        max_queued: usize,
    ) -> Result<Option<JobRecord>, StoreError> {
        let config = config.to_value();
        let id = new_id();
        let now = now_ms();
        // The columns left out start NULL: untyped NULLs in a SELECT list would be text to
        // PostgreSQL, and not assignable to its BIGINT columns.
        let inserted = sqlx::query("INSERT INTO jobs (id, skill_id, state, config, progress, attempts, cancel_requested, created_at) SELECT $1, $2, 'queued', $3, '{}', 0, 0, $4 WHERE (SELECT COUNT(*) FROM jobs WHERE state = 'queued') < $5")
            .bind(&id)
            .bind(skill)
            .bind(config.to_string())
            .bind(now)
            .bind(i64::try_from(max_queued).unwrap_or(i64::MAX))
            .execute(&self.pool)
            .await?
            .rows_affected();
        if inserted == 0 {
            return Ok(None);
        }
        self.get_job(&id)
            .await?
            .ok_or(StoreError::Database(sqlx::Error::RowNotFound))
            .map(Some)
    }

    /// One job.
    pub async fn get_job(&self, id: &str) -> Result<Option<JobRecord>, StoreError> {
        let sql = sqlx::AssertSqlSafe(format!("SELECT {JOB_COLUMNS} FROM jobs WHERE id = $1"));
        let row = sqlx::query(sql).bind(id).fetch_optional(&self.pool).await?;
        Ok(row.as_ref().map(job_from_row).transpose()?)
    }

    /// Claims the oldest queued job for `owner` with a lease until `lease_until` (ms): the
    /// job becomes `running`. On PostgreSQL the row lock is taken with `SKIP LOCKED`, so that
    /// several servers sharing the queue never claim the same job.
    pub async fn claim_job(
        &self,
        owner: &str,
        lease_until: i64,
    ) -> Result<Option<JobRecord>, StoreError> {
        let pick = match self.backend {
            Backend::Sqlite => {
                "SELECT id FROM jobs WHERE state = 'queued' ORDER BY created_at, id LIMIT 1"
            }
            Backend::Postgres => {
                "SELECT id FROM jobs WHERE state = 'queued' ORDER BY created_at, id LIMIT 1 FOR UPDATE SKIP LOCKED"
            }
        };
        let sql = sqlx::AssertSqlSafe(format!(
            "UPDATE jobs SET state = 'running', owner = $1, locked_until = $2, started_at = $3, attempts = attempts + 1 WHERE id = ({pick}) AND state = 'queued' RETURNING {JOB_COLUMNS}"
        ));
        let row = sqlx::query(sql)
            .bind(owner)
            .bind(lease_until)
            .bind(now_ms())
            .fetch_optional(&self.pool)
            .await?;
        Ok(row.as_ref().map(job_from_row).transpose()?)
    }

    /// Extends a running job's lease and records its progress; returns whether someone asked
    /// to cancel it (false also when the job is no longer this owner's).
    pub async fn heartbeat(
        &self,
        job: &str,
        owner: &str,
        lease_until: i64,
        progress: &serde_json::Value,
    ) -> Result<bool, StoreError> {
        let row = sqlx::query("UPDATE jobs SET locked_until = $1, progress = $2 WHERE id = $3 AND owner = $4 AND state = 'running' RETURNING cancel_requested")
            .bind(lease_until)
            .bind(progress.to_string())
            .bind(job)
            .bind(owner)
            .fetch_optional(&self.pool)
            .await?;
        Ok(match row {
            Some(r) => r.try_get::<i64, _>("cancel_requested")? != 0,
            None => false,
        })
    }

    /// Ends a running job owned by `owner`. With a model (succeeded), the model is stored in
    /// the same transaction. Returns false if the job was not this owner's running job.
    pub async fn finish_job(
        &self,
        job: &str,
        owner: &str,
        state: JobState,
        error: Option<&str>,
        progress: &serde_json::Value,
        model: Option<&str>,
    ) -> Result<bool, StoreError> {
        let mut tx = self.begin_write().await?;
        let skill: Option<String> = sqlx::query(
            "SELECT skill_id FROM jobs WHERE id = $1 AND owner = $2 AND state = 'running'",
        )
        .bind(job)
        .bind(owner)
        .fetch_optional(&mut *tx)
        .await?
        .map(|r| r.try_get("skill_id"))
        .transpose()?;
        let Some(skill) = skill else {
            return Ok(false);
        };
        let now = now_ms();
        let model_id = match model {
            Some(body) => {
                let id = new_id();
                sqlx::query("INSERT INTO models (id, skill_id, job_id, body, created_at) VALUES ($1, $2, $3, $4, $5)")
                    .bind(&id)
                    .bind(&skill)
                    .bind(job)
                    .bind(body)
                    .bind(now)
                    .execute(&mut *tx)
                    .await?;
                Some(id)
            }
            None => None,
        };
        sqlx::query("UPDATE jobs SET state = $1, error = $2, progress = $3, finished_at = $4, model_id = $5, owner = NULL, locked_until = NULL WHERE id = $6")
            .bind(state.as_str())
            .bind(error)
            .bind(progress.to_string())
            .bind(now)
            .bind(model_id)
            .bind(job)
            .execute(&mut *tx)
            .await?;
        tx.commit().await?;
        Ok(true)
    }

    /// Jobs that have more than one model: none, unless a job was run to the end twice
    /// (the reliability runs check this after killing the server).
    pub async fn jobs_with_several_models(&self) -> Result<Vec<String>, StoreError> {
        let rows = sqlx::query("SELECT job_id FROM models GROUP BY job_id HAVING COUNT(*) > 1")
            .fetch_all(&self.pool)
            .await?;
        Ok(rows
            .iter()
            .filter_map(|r| r.try_get::<String, _>("job_id").ok())
            .collect())
    }

    /// Puts a running job of `owner` back in the queue (graceful shutdown).
    pub async fn requeue(&self, job: &str, owner: &str) -> Result<(), StoreError> {
        sqlx::query("UPDATE jobs SET state = 'queued', owner = NULL, locked_until = NULL WHERE id = $1 AND owner = $2 AND state = 'running'")
            .bind(job)
            .bind(owner)
            .execute(&self.pool)
            .await?;
        Ok(())
    }

    /// Requeues running jobs whose lease ran out before `now` (their server died), or, with
    /// `all`, every running job (an embedded store at start-up: no other process can own
    /// one). Returns how many.
    pub async fn recover(&self, now: i64, all: bool) -> Result<u64, StoreError> {
        let result = if all {
            sqlx::query("UPDATE jobs SET state = 'queued', owner = NULL, locked_until = NULL WHERE state = 'running'")
                .execute(&self.pool)
                .await?
        } else {
            sqlx::query("UPDATE jobs SET state = 'queued', owner = NULL, locked_until = NULL WHERE state = 'running' AND locked_until < $1")
                .bind(now)
                .execute(&self.pool)
                .await?
        };
        Ok(result.rows_affected())
    }

    /// Cancels a job: a queued one ends at once, a running one is asked to stop. Returns the
    /// job after the request, or `None` if it does not exist.
    pub async fn cancel_job(&self, id: &str) -> Result<Option<JobRecord>, StoreError> {
        sqlx::query("UPDATE jobs SET state = 'cancelled', error = 'cancelled before it started', finished_at = $1 WHERE id = $2 AND state = 'queued'")
            .bind(now_ms())
            .bind(id)
            .execute(&self.pool)
            .await?;
        sqlx::query("UPDATE jobs SET cancel_requested = 1 WHERE id = $1 AND state = 'running'")
            .bind(id)
            .execute(&self.pool)
            .await?;
        self.get_job(id).await
    }

    /// The newest learned model of a skill (skill JSON).
    pub async fn latest_model(&self, skill: &str) -> Result<Option<String>, StoreError> {
        self.text_by_key(
            "SELECT body FROM models WHERE skill_id = $1 ORDER BY created_at DESC, id DESC LIMIT 1",
            skill,
        )
        .await
    }

    /// The job that learned the newest model of a skill, which holds its recording.
    pub async fn latest_model_job(&self, skill: &str) -> Result<Option<String>, StoreError> {
        self.text_by_key(
            "SELECT job_id FROM models WHERE skill_id = $1 ORDER BY created_at DESC, id DESC LIMIT 1",
            skill,
        )
        .await
    }

    /// The id of the newest learned model of a skill.
    pub async fn latest_model_id(&self, skill: &str) -> Result<Option<String>, StoreError> {
        self.text_by_key(
            "SELECT id FROM models WHERE skill_id = $1 ORDER BY created_at DESC, id DESC LIMIT 1",
            skill,
        )
        .await
    }

    /// A model's skill JSON.
    pub async fn model_body(&self, id: &str) -> Result<Option<String>, StoreError> {
        self.text_by_key("SELECT body FROM models WHERE id = $1", id)
            .await
    }

    /// The one text column of the row that `sql` selects by its one parameter `key`.
    async fn text_by_key(
        &self,
        sql: &'static str,
        key: &str,
    ) -> Result<Option<String>, StoreError> {
        let row = sqlx::query(sql)
            .bind(key)
            .fetch_optional(&self.pool)
            .await?;
        Ok(row.map(|r| r.try_get(0)).transpose()?)
    }

    /// Counts of jobs per state (for metrics and tests).
    pub async fn job_counts(&self) -> Result<Vec<(String, i64)>, StoreError> {
        let rows =
            sqlx::query("SELECT state, COUNT(*) AS n FROM jobs GROUP BY state ORDER BY state")
                .fetch_all(&self.pool)
                .await?;
        Ok(rows
            .iter()
            .map(|r| Ok((r.try_get("state")?, r.try_get("n")?)))
            .collect::<Result<_, sqlx::Error>>()?)
    }

    /// Closes the pool.
    pub async fn close(&self) {
        self.pool.close().await;
    }
}
