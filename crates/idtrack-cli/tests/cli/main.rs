//! The `idtrack` binary's integration tests, in one test binary (one link instead of one per file).

mod common;
mod config_cli;
mod data_cli;
mod diagnose_cli;
mod experiments_cli;
mod export_cli;
mod face_cli;
mod identify_cli;
mod moving_robot;
mod node_camera;
mod node_cli;
mod node_fastdds_cli;
mod node_faults_cli;
mod node_follow_cli;
mod node_outputs_cli;
mod numbers_cli;
mod sim_ros2_cli;
mod soak_cli;
mod track_bag;
mod track_sim_cli;
