//! The end of every run command: the envelope table, the end-of-run envelope check and the exit code.

use super::RunArgs;
use crate::record::Summary;
use crate::scenario::Scenario;

/// Prints the run's table and, unless `--no-check`, its envelope report; 0 when both held, else 1.
pub fn finish(
    args: &RunArgs,
    scenario: &Scenario,
    out_dir: &std::path::Path,
    summary: &Summary,
) -> anyhow::Result<i32> {
    print!("{}", summary.table());
    let mut code = if summary.ok { 0 } else { 1 };
    if !args.no_check {
        match crate::envelope::check_after_run(scenario, out_dir)? {
            Some(report) => {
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
