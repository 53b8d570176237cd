//! Embeds an rpath to the libpython that pyo3 was configured against, so the
//! binary does not pick up a different system libpython at run time.
fn main() {
    pyo3_build_config::add_libpython_rpath_link_args();
}
