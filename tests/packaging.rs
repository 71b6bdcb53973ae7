//! The Dockerfile and the README must agree on how the binary is built and which port it serves on; no container
//! engine runs here, so this is checked textually.

fn read(p: &str) -> String {
    std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/").to_string() + p).unwrap()
}

const BUILD: &str = "cargo build --release --locked --bin gta1";

#[test]
fn dockerfile_and_readme_name_the_same_build_command_and_port() {
    let docker = read("Dockerfile");
    let readme = read("README.md");
    let main = read("src/main.rs");
    assert!(
        docker.contains(&format!("RUN {BUILD}")),
        "Dockerfile does not build with `{BUILD}`"
    );
    assert!(readme.contains(BUILD), "README does not show `{BUILD}`");
    // The runtime image carries the oneDNN library the default backend loads.
    assert!(
        docker.contains("libdnnl3"),
        "the runtime image must install oneDNN (libdnnl3.x)"
    );
    let port = main
        .split("env = \"GTA1_PORT\", default_value_t = ")
        .nth(1)
        .and_then(|s| s.split(')').next())
        .expect("the --port default in src/main.rs");
    assert!(
        docker.contains(&format!("EXPOSE {port}")),
        "Dockerfile must EXPOSE {port}"
    );
    assert!(
        docker.contains(&format!("127.0.0.1:{port}/health")),
        "HEALTHCHECK must probe /health on {port}"
    );
    assert!(
        readme.contains(&format!("-p {port}:{port}")),
        "README must show the container port {port}"
    );
    assert!(readme.contains("docker build -t gta1 ."));
    // Runtime hygiene.
    assert!(docker.contains("USER gta1"), "run as a non-root user");
    assert!(docker.contains("VOLUME [\"/data/hf\"]") && docker.contains("HF_HOME=/data/hf"));
    assert!(docker.contains("ENTRYPOINT [\"gta1\", \"serve\"]"));
}
