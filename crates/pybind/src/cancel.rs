//! `cohydra._core.CancelToken`: the core's [`cohydra_core::sim::CancelToken`] for Python — a run
//! (`simulate`, `simulate_rig`, `simulate_callback`) or a batch (`BatchRun`) given a token stops when
//! it is cancelled: by `cancel()` from any thread, by Ctrl-C during the run, or by a trigger set in
//! advance (after N finished samples of a batch, at a simulated time of a run), which makes
//! interruption deterministic.

use std::sync::Arc;

use cohydra_core::sim::CancelToken as CoreToken;
use pyo3::prelude::*;

use crate::{config_err, guard};

/// A cancellation token (see the module docs).
#[pyclass(frozen, module = "cohydra._core", name = "CancelToken")]
pub(crate) struct CancelToken {
    pub(crate) inner: Arc<CoreToken>,
}

#[pymethods]
impl CancelToken {
    /// A token, optionally with triggers: `after_samples` (finished samples of a batch) and
    /// `at_time` (simulated seconds of a run, checked at each progress report: about 100 per run).
    #[new]
    #[pyo3(signature = (after_samples=None, at_time=None))]
    fn new(after_samples: Option<usize>, at_time: Option<f64>) -> PyResult<Self> {
        guard(|| {
            let inner = CoreToken::new();
            if let Some(n) = after_samples {
                inner.cancel_after_samples(n);
            }
            if let Some(t) = at_time {
                if !(t.is_finite() && t >= 0.0) {
                    return Err(config_err("at_time", format!("must be a finite time ≥ 0 s, got {t}")));
                }
                inner.cancel_at_time(t);
            }
            Ok(CancelToken { inner: Arc::new(inner) })
        })
    }

    /// Cancel now (thread-safe; the run or batch stops at its next check).
    fn cancel(&self) -> PyResult<()> {
        guard(|| {
            self.inner.cancel();
            Ok(())
        })
    }

    /// Whether the token was cancelled (by `cancel()`, Ctrl-C or a trigger).
    #[getter]
    fn cancelled(&self) -> PyResult<bool> {
        guard(|| Ok(self.inner.is_cancelled()))
    }

    /// The sample trigger, or None.
    #[getter]
    fn after_samples(&self) -> PyResult<Option<usize>> {
        guard(|| Ok(self.inner.after_samples()))
    }

    /// The time trigger (s), or None.
    #[getter]
    fn at_time(&self) -> PyResult<Option<f64>> {
        guard(|| Ok(self.inner.at_time()))
    }

    /// Count `done` finished samples in all (for a backend that runs samples outside `BatchRun`,
    /// e.g. Dask): fires the sample trigger when reached.
    fn sample_finished(&self, done: usize) -> PyResult<()> {
        guard(|| {
            self.inner.sample_finished(done);
            Ok(())
        })
    }

    fn __repr__(&self) -> PyResult<String> {
        guard(|| {
            Ok(format!(
                "CancelToken(cancelled={}, after_samples={:?}, at_time={:?})",
                self.inner.is_cancelled(),
                self.inner.after_samples(),
                self.inner.at_time()
            ))
        })
    }
}

/// Register the class of this file.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<CancelToken>()
}
