//! External nodes (docs/protocol.md): inside node i's `shoal __node` process, open the link,
//! then start the scenario's command with the run's iceoryx2 prefix and root in its
//! environment, or, for `attach`, say what a process started by hand needs and wait for it.

use crate::scenario::{NodeRef, Scenario};
use shoal_agents::config::{ExternalConfig, ExternalKind};
use shoal_external::NodeKind;
use shoal_runtime::external::{ExternalLogic, ExternalSetup, Role};
use shoal_runtime::transport::RunIpc;
use shoal_runtime::NodeRunner;
use std::os::unix::process::CommandExt;
use std::path::Path;
use std::process::Command;
use std::time::Duration;

/// Node `index`'s external table, if it is an external node.
pub fn external_config(s: &Scenario, index: usize) -> Option<&ExternalConfig> {
    s.node(index)?.external()
}

/// Does the scenario have any external node?
pub fn any_external(s: &Scenario) -> bool {
    (0..s.node_count()).any(|i| external_config(s, i).is_some())
}

/// What `shoal check` says of a scenario's external nodes: the commands `shoal run` will
/// execute (as the user, from the current folder), and the nodes that wait for an attach.
/// Empty without external nodes.
pub fn describe_commands(s: &Scenario) -> String {
    let names = s.node_names();
    let mut lines = Vec::new();
    for (i, name) in names.iter().enumerate() {
        let Some(ext) = external_config(s, i) else {
            continue;
        };
        if ext.attach {
            lines.push(format!(
                "  node {name}: none, it waits {} s for a process started by hand (attach)",
                ext.timeout_s
            ));
        } else {
            let argv: Vec<String> = ext.command.iter().map(|a| format!("{a:?}")).collect();
            lines.push(format!("  node {name}: {}", argv.join(" ")));
        }
    }
    if lines.is_empty() {
        return String::new();
    }
    format!(
        "external commands `shoal run` will execute, as you, from the current folder:\n{}\n",
        lines.join("\n")
    )
}

/// The environment an external process is given (and an attaching one needs).
fn environment(ipc: &RunIpc, index: usize, name: &str) -> Vec<(&'static str, String)> {
    vec![
        ("SHOAL_IOX2_PREFIX", ipc.prefix.clone()),
        ("SHOAL_IOX2_ROOT", ipc.root.clone()),
        ("SHOAL_NODE_INDEX", index.to_string()),
        ("SHOAL_NODE_NAME", name.to_string()),
    ]
}

/// The runner of external node `index`: the link is open and its process started (or, for
/// `attach`, announced on stderr and in `attach-<name>.env` in the output folder).
pub fn node_runner(
    s: &Scenario,
    index: usize,
    ext: &ExternalConfig,
    ipc: &RunIpc,
    out: &Path,
) -> Result<NodeRunner, String> {
    let names = s.node_names();
    let name = names[index].clone();
    let role = match s.node(index).ok_or("no such node")? {
        NodeRef::Vehicle(v) => Role::Vehicle(v.clone()),
        NodeRef::Target(t) => Role::Target(t.clone()),
    };
    let setup = ExternalSetup {
        ipc: ipc.clone(),
        index,
        name: name.clone(),
        nodes: names.len(),
        kind: match ext.kind {
            ExternalKind::Controller => NodeKind::Controller,
            ExternalKind::Full => NodeKind::Full,
        },
        role,
        world: s.world.clone(),
        tick_s: s.sim.tick_s,
        total_ticks: s.total_ticks(),
        seed: s.seed,
        substeps: s.sim.physics_substeps,
        final_window_from_s: s.final_window_from_s(),
        hello_timeout: Duration::from_secs_f64(ext.timeout_s),
        min_payload_bytes: crate::fleet::min_payload_bytes(s, index),
    };
    let mut logic = ExternalLogic::open(setup)?;
    let env = environment(ipc, index, &name);
    if ext.attach {
        let line: Vec<String> = env.iter().map(|(k, v)| format!("{k}={v}")).collect();
        let file = out.join(format!("attach-{name}.env"));
        std::fs::write(&file, line.join("\n") + "\n")
            .map_err(|e| format!("{}: {e}", file.display()))?;
        eprintln!(
            "shoal: node {name} waits {} s for an external {} node; start it with {} (also in {})",
            ext.timeout_s,
            match ext.kind {
                ExternalKind::Controller => "controller",
                ExternalKind::Full => "full",
            },
            line.join(" "),
            file.display()
        );
    } else {
        let mut cmd = Command::new(&ext.command[0]);
        cmd.args(&ext.command[1..]).envs(env);
        // The process ends with its node process, whatever ends that.
        unsafe {
            cmd.pre_exec(|| {
                libc::prctl(libc::PR_SET_PDEATHSIG, libc::SIGTERM);
                Ok(())
            });
        }
        let child = cmd
            .spawn()
            .map_err(|e| format!("external command {:?}: {e}", ext.command[0]))?;
        logic.set_child(child);
    }
    let faults: Vec<shoal_agents::FaultConfig> = s
        .faults
        .iter()
        .filter(|f| f.node == name)
        .cloned()
        .collect();
    Ok(NodeRunner::new(
        index,
        names,
        crate::fleet::node_kind(s, index),
        Box::new(logic),
        s.sim.tick_s,
        s.seed,
        faults,
    )
    .with_min_payload_bytes(crate::fleet::min_payload_bytes(s, index)))
}
