//! Words of the binaries' messages.

/// `n` and the noun, plural unless `n` is 1: `count(1, "campaign")` is "1 campaign",
/// `count(36, "campaign")` "36 campaigns" (nouns of this project take an `s`).
pub fn count<N: std::fmt::Display + PartialEq + From<u8> + Copy>(n: N, noun: &str) -> String {
    if n == N::from(1) { format!("1 {noun}") } else { format!("{n} {noun}s") }
}

/// `n` and the noun as `one` or `many`: `count_as(3, "rigid body", "rigid bodies")`.
pub fn count_as(n: usize, one: &str, many: &str) -> String {
    if n == 1 { format!("1 {one}") } else { format!("{n} {many}") }
}

#[cfg(test)]
mod tests {
    #[test]
    fn one_is_singular_and_others_plural() {
        assert_eq!(super::count(1_usize, "condition"), "1 condition");
        assert_eq!(super::count(0_u32, "condition"), "0 conditions");
        assert_eq!(super::count(18_usize, "force platform"), "18 force platforms");
        assert_eq!(super::count(1_u64, "campaign"), "1 campaign");
        assert_eq!(super::count_as(2, "rigid body", "rigid bodies"), "2 rigid bodies");
        assert_eq!(super::count_as(1, "rigid body", "rigid bodies"), "1 rigid body");
    }
}
