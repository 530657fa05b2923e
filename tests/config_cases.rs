//! Bad configurations are refused with a message naming the key and the
//! allowed range. Each file in `tests/configs/bad/` carries the expected
//! message in a `# expect:` comment beside the bad line.

use rodflow::Config;

#[test]
fn every_bad_config_is_refused_with_its_message() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/configs/bad");
    let mut n = 0;
    for entry in std::fs::read_dir(&dir).unwrap() {
        let path = entry.unwrap().path();
        let text = std::fs::read_to_string(&path).unwrap();
        let expect = text
            .split("# expect:")
            .nth(1)
            .expect("an expect comment")
            .trim();
        let expect = expect.lines().next().unwrap().trim();
        let err = Config::from_toml(&text)
            .expect_err(&format!("{} must be refused", path.display()))
            .to_string();
        assert!(
            err.contains(expect),
            "{}: got `{err}`, expected `{expect}`",
            path.display()
        );
        n += 1;
    }
    assert!(n >= 10);
}

#[test]
fn good_configs_are_accepted() {
    for text in [
        "",
        "[particles]\naspect_ratio = 1.0\n",
        "[particles]\ncount = 4000\naspect_ratio = 3.0\n[contact]\nfriction = 0.0\n",
        "[shear]\ninertial_number = 0.001\n[run]\nthreads = 1\nseed = 42\n",
        &rodflow::config::template::default_toml(),
    ] {
        Config::from_toml(text).unwrap_or_else(|e| panic!("`{text}` refused: {e}"));
    }
}
