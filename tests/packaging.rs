//! The Dockerfiles, the build script and the README agree on how the binary is built and which port it serves
//! on. What the CPU image does is run for real by tests/image.rs; these agreements are checked without a
//! container engine (and cover the GPU image, which CI builds but cannot run).

fn read(p: &str) -> String {
    std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/").to_string() + p).unwrap()
}

/// The images' build: the `dist` profile (release code without debug info, Cargo.toml).
const BUILD: &str = "cargo build --profile dist --locked";

#[test]
fn dockerfiles_script_and_readme_agree() {
    let cpu = read("Dockerfile");
    let gpu = read("deploy/Dockerfile.cuda");
    let readme = read("README.md");
    let main = read("src/main.rs");
    let cargo = read("Cargo.toml");
    assert!(cargo.contains("[profile.dist]") && cargo.contains("strip = true"));
    assert!(
        readme.contains("cargo build --release --locked --bin gta1"),
        "README shows the release build"
    );
    assert!(
        readme.contains("deploy/build-image.sh"),
        "README's image line uses the build script"
    );
    // The runtime image carries the oneDNN library the default backend loads.
    assert!(
        cpu.contains("libdnnl3"),
        "the runtime image must install oneDNN (libdnnl3.x)"
    );
    let port = main
        .split("env = \"GTA1_PORT\", default_value_t = ")
        .nth(1)
        .and_then(|s| s.split(')').next())
        .expect("the --port default in src/main.rs");
    assert!(
        readme.contains(&format!("-p {port}:{port}")),
        "README must show the container port {port}"
    );
    for (name, docker) in [("Dockerfile", &cpu), ("deploy/Dockerfile.cuda", &gpu)] {
        assert!(
            docker.contains(BUILD),
            "{name} does not build with `{BUILD}`"
        );
        assert!(
            docker.contains(&format!("EXPOSE {port}"))
                && docker.contains(&format!("GTA1_PORT={port}")),
            "{name} must EXPOSE {port} and set GTA1_PORT={port}"
        );
        assert!(
            docker.contains(&format!("127.0.0.1:${{GTA1_PORT:-{port}}}/health")),
            "{name}: HEALTHCHECK must probe /health on GTA1_PORT"
        );
        assert!(
            docker.contains("USER 10001:10001"),
            "{name}: a numeric non-root user"
        );
        assert!(
            docker.contains("GTA1_HOST=0.0.0.0"),
            "{name}: listen on all interfaces"
        );
        assert!(
            docker.contains("VOLUME [\"/data/hf\"]") && docker.contains("HF_HOME=/data/hf"),
            "{name}: the hub cache on a volume"
        );
        assert!(
            docker.contains("ENTRYPOINT [\"gta1\", \"serve\"]"),
            "{name}"
        );
        assert!(docker.contains("STOPSIGNAL SIGTERM"), "{name}");
    }
    let script = read("deploy/build-image.sh");
    assert!(
        script.contains("--format docker"),
        "buildah's OCI format would drop the HEALTHCHECK"
    );
}
