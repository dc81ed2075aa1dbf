//! Error types of the crate: the shared parameter-file error.

pub use sailbench_params::ParamsError;
