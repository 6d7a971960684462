//! pyo3's configuration flags for this crate: `Py_GIL_DISABLED` on an interpreter without the
//! global lock, where `crate::exclusive` takes its busy flag with a compare-exchange.

fn main() {
    pyo3_build_config::use_pyo3_cfgs();
}
