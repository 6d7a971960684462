//! Integration tests of phri-core: one test binary, one module per core module.

mod common;
mod dynamics;
mod plant;
