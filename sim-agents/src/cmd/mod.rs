//! The commands of `pushoff-agent`, one module each, and the skill lookup they share.

pub(crate) mod agent;
pub(crate) mod mount;
pub(crate) mod rollout;
pub(crate) mod scan;

use anyhow::Context as _;
use pushoff_proto::Condition;

/// `condition`'s skill in `lib`, or an error naming the condition.
pub(crate) fn skill_of<'a>(
    lib: &'a pushoff_proto::SkillLibrary,
    condition: &Condition,
) -> anyhow::Result<&'a pushoff_proto::ConditionSkill> {
    lib.get(condition).with_context(|| format!("the skill library has no {condition}"))
}
