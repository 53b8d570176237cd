//! Which law a follower runs: its override or the default, and the table it comes from. What a
//! law means (its bounds, broadcasts, gains and controller) is its own module's (`core::law`).

use crate::core::LawSpec;
use crate::scenario::file::ScenarioFile;

/// Follower i's law (1-based): its override, or the default.
pub(in crate::scenario) fn law_of(file: &ScenarioFile, i: usize) -> LawSpec {
    file.controller_override
        .iter()
        .rev()
        .find(|o| o.followers.contains(&i))
        .map_or(file.controller, |o| o.law)
}

/// The table follower `follower`'s law comes from (1-based), as the validator names it:
/// `controller_override[k].law` or `controller`.
pub(in crate::scenario) fn law_table(f: &ScenarioFile, follower: usize) -> String {
    match f
        .controller_override
        .iter()
        .rposition(|o| o.followers.contains(&follower))
    {
        Some(k) => format!("controller_override[{}].law", k + 1),
        None => "controller".into(),
    }
}

#[cfg(test)]
mod tests {
    use crate::core::{LawName, LawSpec};

    /// A law's name is its table's `kind`, and one of `LawName::NAMES`.
    #[test]
    fn every_law_is_named_as_its_kind() {
        let tables = [
            "kind = \"et_eso_dsc\"\nk1 = 1\nk2 = 1\nk3 = 1\nkappa1 = 1\nkappa2 = 1\nl = 1\nb_hat = 1\nh1 = 1\nh2 = 1",
            "kind = \"linear\"\nkp = 1\nkv = 1\nka = 1\nkd = 1",
            "kind = \"acc\"\ntime_gap_s = 1\nlambda_per_s = 1",
            "kind = \"path_cacc\"\nc1 = 0.5\nxi = 1\nomega_n_rad_per_s = 1",
            "kind = \"ploeg\"\ntime_gap_s = 1\nkp = 1\nkd = 1",
            "kind = \"degraded_cacc\"\ntime_gap_s = 1\nkp = 1\nkd = 1\nv2v_timeout_s = 1\nestimator_time_constant_s = 1",
            "kind = \"sumo_cc\"\nmodel = \"acc\"",
        ];
        for t in tables {
            let law: LawSpec = toml::from_str(t).unwrap();
            let kind = t.lines().next().unwrap();
            assert_eq!(kind, format!("kind = \"{}\"", law.name()));
            assert_eq!(LawName::of(&law).as_str(), law.name());
        }
        assert_eq!(LawName::NAMES.len(), tables.len());
    }
}
