//! The default configuration as commented TOML (`rodflow config`), from
//! the declarations of `config/keys.rs`.

use super::keys::KEYS;
use super::Config;

/// The full default configuration, each value with its comment (the keys
/// of every contact law included).
pub fn default_toml() -> String {
    written(&Config::default(), &[])
}

/// `config` as TOML with a comment line above every value, without the
/// `[contact]` keys its law does not read (`LawKind::foreign_keys`).
pub fn commented(config: &Config) -> String {
    written(config, config.contact.law.foreign_keys())
}

fn written(config: &Config, foreign: &[&str]) -> String {
    let table = toml::Table::try_from(config).expect("config serialises");
    let mut out = String::from(
        "# rodflow configuration. Units: mean diameter d, density rho and stiffness k are 1.\n\
         # Axes: x flow, y velocity gradient, z vorticity. Any value may be overridden\n\
         # on the command line with --set section.key=value.\n",
    );
    let mut last = "";
    for key in KEYS {
        let (section, name, doc) = (key.section, key.name, key.doc);
        if section == "contact" && foreign.contains(&name) {
            continue;
        }
        if section != last {
            out.push_str(&format!("\n[{section}]\n"));
            last = section;
        }
        let value = &table[section][name];
        out.push_str(&format!("# {doc}\n{name} = {value}\n"));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_linear_configuration_hashes_and_writes_as_before_the_contact_laws() {
        // The hash the version before `contact.law` gave this configuration
        // (a 300-grain default run, summary.json of 0ffac70's binary): the
        // linear law's runs kept their hashes and config.toml text.
        let c = crate::config::overrides::resolve(
            "",
            &["particles.count=300".into(), "run.strain=2".into()],
        )
        .unwrap();
        assert_eq!(format!("{:016x}", c.hash()), "6866707210f14f0f");
        let text = commented(&c);
        for key in [
            "law",
            "youngs_modulus",
            "poisson_ratio",
            "tangential_damping",
        ] {
            assert!(
                !text.contains(&format!("\n{key} = ")),
                "{key} in a linear config.toml"
            );
        }
        let mut h = c.clone();
        h.contact.law = crate::config::LawKind::HertzMindlin;
        assert_ne!(h.hash(), c.hash());
        assert!(commented(&h).contains("\nyoungs_modulus = 100.0\n"));
    }

    #[test]
    fn every_value_is_documented_and_the_template_parses_back() {
        let table = toml::Table::try_from(Config::default()).unwrap();
        let n: usize = table.values().map(|s| s.as_table().unwrap().len()).sum();
        assert_eq!(n, KEYS.len(), "KEYS must list every configuration value");
        let parsed = Config::from_toml(&default_toml()).unwrap();
        assert_eq!(parsed, Config::default());
    }
}
