//! Integration tests of phri-core: one test binary, one module per core module.

mod common;
mod contact;
mod controller;
mod controller_generators;
mod detect;
mod dynamics;
mod generators;
mod identify;
mod observer;
mod observer_conventions;
mod plant;
mod reliability;
mod replay;
mod stability;
