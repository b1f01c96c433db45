//! The integration tests of the `elastica` crate, one module per area, compiled as one crate
//! (one link instead of one per file; see the README's development section).

mod basis_io;
mod cli_bench;
mod cli_info;
mod cli_problems;
mod common;
mod config_names;
mod elastic_distance_geodesic;
mod elastic_distance_properties;
mod eval_distances;
mod geometry_tape;
mod h2_cli;
mod h2_derivatives;
mod h2_fused;
mod h2_hessian;
mod h2_matrix;
mod h2_properties;
mod h2_reference;
mod match_scan;
mod mesh_geometry;
mod mesh_io;
mod mesh_topology;
mod newton;
mod prealign;
mod precondition;
mod problem_geodesic;
mod problem_mean_matching;
mod render_png;
mod render_svg;
mod retrieval;
mod retrieval_cli;
mod srnf_distance;
mod varifold_cli;
mod varifold_derivatives;
mod varifold_fast;
mod varifold_properties;
