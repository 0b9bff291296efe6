//! `pushoff query`.

use pushoff_proto::net::CommonArgs;
use pushoff_proto::{Condition, outln};

/// Asks the server for the skill of `robot` at `condition` and prints the answer as JSON.
pub fn run(net: &CommonArgs, robot: &str, condition: &Condition, timeout_ms: u64) -> anyhow::Result<()> {
    let client = pushoff_client::SkillClient::connect(net, std::time::Duration::from_millis(timeout_ms))?;
    let answer = client.skill(robot, condition)?;
    outln!("{}", serde_json::to_string_pretty(&answer)?);
    Ok(())
}
