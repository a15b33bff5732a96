//! `faultmon-lab experiment`: which study the flags ask for, run on which configs and sessions,
//! and where its page goes (through [`report::write_page`](super::report::write_page)).

use super::report::write_page;
use super::study::{attribution_real, attribution_sim, experiment, real_study_markdown, Study};
use crate::error::LabError;

/// What `faultmon-lab experiment` was asked: the configs, the study's size, where to write.
#[derive(Debug, Clone)]
pub struct ExperimentRequest {
    /// The simulated robot's config.
    pub config: std::path::PathBuf,
    /// The study's size.
    pub size: Study,
    /// The simulated robot's motion profile.
    pub profile: crate::sim::MotionProfile,
    /// The suite of robots instead of the one of `config`.
    pub suite: bool,
    /// The rate table instead (and nothing else).
    pub rates: bool,
    /// The fresh-bias study instead (and nothing else).
    pub bias: bool,
    /// The latency study instead (and nothing else).
    pub latency: bool,
    /// Where Figure 3 goes.
    pub figure: std::path::PathBuf,
    /// The simulated robot with its gyro.
    pub imu_config: std::path::PathBuf,
    /// The real robot's config.
    pub real_config: std::path::PathBuf,
    /// The real robot with its gyro.
    pub real_imu_config: std::path::PathBuf,
    /// The real recordings, when there are any (`None`: the real-data studies are skipped, and
    /// said so).
    pub real_source: Option<crate::replay::Source>,
    /// The directory of the real recordings that was asked for (for the message).
    pub real: std::path::PathBuf,
    /// Where the generated results pages go.
    pub markdown: Option<std::path::PathBuf>,
}

/// Simulated starts per fault kind in the fresh-bias study (the issue asks for at least 50).
pub const BIAS_STARTS: usize = 50;

/// The real sessions of the request, read for `cfg`; none (said on stdout) when it has none.
fn real_sessions(
    r: &ExperimentRequest,
    cfg: &faultmon_config::Config,
) -> Result<Vec<crate::recording::Recording>, LabError> {
    match &r.real_source {
        Some(source) => {
            crate::replay::load_recordings(cfg, source, &[], 0.0, crate::bag::Purpose::Monitor)
        }
        None => {
            println!("real sessions SKIPPED: {} not found", r.real.display());
            Ok(Vec::new())
        }
    }
}

/// `faultmon-lab experiment`: the simulated study (or the suite), the attribution study, the
/// real-data study and its generated page.
pub fn run_experiment(r: &ExperimentRequest) -> Result<(), LabError> {
    use crate::error::load;
    use crate::replay;
    let cfg = load(&r.config)?;
    let size = r.size;
    if r.rates {
        let robot = crate::sim::SimParams {
            profile: r.profile,
            ..crate::sim::SimParams::default()
        };
        let mut table = super::rates::rates_markdown(&cfg, &robot, -0.2, size.runs, 1.0)?;
        // The real sessions' config is read only when there are real sessions.
        if r.real_source.is_some() {
            let real_cfg = load(&r.real_config)?;
            let recs = real_sessions(r, &real_cfg)?;
            table.push('\n');
            table.push_str(&super::rates::real_rates_markdown(&real_cfg, &recs, -0.2));
        } else {
            println!("real sessions SKIPPED: {} not found", r.real.display());
        }
        print!("{table}");
        if let Some(dir) = &r.markdown {
            write_page(dir, "rates.md", "the rate study, `--rates`", &table)?;
        }
        return Ok(());
    }
    if r.latency {
        let real_imu = load(&r.real_imu_config)?;
        let recs = real_sessions(r, &real_imu)?;
        let table = crate::experiment::latency::latency_markdown(
            &real_imu,
            &r.real_imu_config.display().to_string(),
            &recs,
            &load(&r.imu_config)?,
            &r.imu_config.display().to_string(),
        );
        print!("{table}");
        if let Some(dir) = &r.markdown {
            write_page(dir, "latency.md", "the latency study, `--latency`", &table)?;
        }
        return Ok(());
    }
    if r.bias {
        let robot = crate::sim::SimParams {
            profile: r.profile,
            ..crate::sim::SimParams::default()
        };
        let real_imu = load(&r.real_imu_config)?;
        let recs = real_sessions(r, &real_imu)?;
        let table = crate::experiment::bias::bias_markdown(
            &load(&r.imu_config)?,
            &robot,
            &real_imu,
            &recs,
            BIAS_STARTS,
        )?;
        print!("{table}");
        if let Some(dir) = &r.markdown {
            write_page(dir, "bias.md", "the fresh-bias study, `--bias`", &table)?;
        }
        return Ok(());
    }
    if r.suite {
        let tables = super::suite::suite(&cfg, &size)?;
        if let Some(dir) = &r.markdown {
            write_page(
                dir,
                "suite.md",
                "the suite of simulated robots, `--suite`",
                &tables,
            )?;
        }
    } else {
        let robot = crate::sim::SimParams {
            profile: r.profile,
            ..crate::sim::SimParams::default()
        };
        let table = experiment(&cfg, &robot, &size, Some(&r.figure))?;
        if let Some(dir) = &r.markdown {
            write_page(dir, "simulated.md", "the simulated study", &table)?;
        }
        attribution_sim(&load(&r.imu_config)?, &cfg, &robot, &size)?;
    }
    let Some(source) = &r.real_source else {
        println!("\nreal-data study SKIPPED: {} not found", r.real.display());
        return Ok(());
    };
    let real_cfg = load(&r.real_config)?;
    // Read once, for both studies (the two configs describe the same robot).
    let recs = replay::load_recordings(&real_cfg, source, &[], 0.0, crate::bag::Purpose::Monitor)?;
    let table = real_study_markdown(&real_cfg, &recs, &source.describe(), &r.real_config);
    print!("\n{table}");
    if let Some(dir) = &r.markdown {
        write_page(dir, "real-data.md", "the real-data study", &table)?;
    }
    let real_imu = load(&r.real_imu_config)?;
    attribution_real(&real_imu, &real_cfg, &recs, &r.real_imu_config)
}
