//! The end of every run command: the envelope table, the end-of-run envelope check and the exit code.

use super::RunArgs;
use crate::envelope::{self, Envelope};
use crate::runner::RunResult;
use crate::scenario::Scenario;

/// Prints the run's table and, unless `--no-check`, its report against `envelope` (found and
/// fitted before the run); 0 when both held, else 1.
pub fn finish(
    args: &RunArgs,
    scenario: &Scenario,
    envelope: Option<&Envelope>,
    out_dir: &std::path::Path,
    result: &RunResult,
) -> anyhow::Result<i32> {
    let summary = &result.summary;
    print!("{}", summary.table());
    let mut code = if summary.ok { 0 } else { 1 };
    if !args.no_check {
        match envelope {
            Some(env) => {
                let report = envelope::check_after_run(env, summary, &result.figures, out_dir)?;
                print!("{}", report.table());
                if !report.passed() {
                    code = 1;
                }
            }
            None => println!("no envelope file next to {}", scenario.path.display()),
        }
    }
    println!("wrote {}", out_dir.display());
    Ok(code)
}
