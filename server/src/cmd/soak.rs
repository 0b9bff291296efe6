//! `pushoff-server soak`: a real server (this binary's `run`, a child process) and agent
//! processes (`pushoff-agent run`) that join, leave, get `kill -9`, `SIGSTOP`/`SIGCONT` and lose
//! their network at random for a given time, from a seed. Each agent reaches the server through
//! its own loopback proxy, so "losing the network" is a partition: the proxy stops moving bytes
//! both ways (nothing is closed; Zenoh's own lease notices the silence) and refuses new
//! connections until it heals. Afterwards every agent is healed and the run completes; the
//! command prints the trials issued, completed, re-issued, refused and lost, the server's
//! resident memory after the first minute and at the end, and whether the run's `table3.csv`
//! equals offline `optimize` of the same plan byte for byte.

use std::io::{Read as _, Write as _};
use std::net::{Shutdown, SocketAddr, TcpListener, TcpStream};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use super::BudgetArgs;
use anyhow::Context as _;
use pushoff_proto::net::CommonArgs;
use pushoff_proto::{Message as _, RunSummary, ServerStatus, keys, outln};
use pushoff_skill::Rng;
use zenoh::Wait as _;

/// What `soak` is told.
#[derive(Debug, clap::Args)]
pub(crate) struct SoakArgs {
    /// Minutes of churn.
    #[arg(long, default_value_t = 10.0)]
    pub(crate) minutes: f64,
    /// Agent places (an agent killed or gone is replaced after 1-5 s).
    #[arg(long, default_value_t = 4)]
    pub(crate) agents: usize,
    /// Seed of the chaos and of the run.
    #[arg(long, default_value_t = 1)]
    pub(crate) seed: u64,
    /// Output folder (the run's results in OUT/run, the offline ones in OUT/offline, logs).
    #[arg(long, default_value = "soak-out")]
    pub(crate) out: PathBuf,
    /// The agent binary (default: pushoff-agent beside this binary, else on the PATH).
    #[arg(long)]
    pub(crate) agent_binary: Option<PathBuf>,
    /// Robots of the run, comma-separated.
    #[arg(long, default_value = "pushbot,ballbot")]
    pub(crate) robots: String,
    /// Conditions of the run, comma-separated (default: every condition of the library).
    #[arg(long)]
    pub(crate) conditions: Option<String>,
    #[command(flatten)]
    pub(crate) budget: BudgetArgs,
    /// The run's lease, seconds (a SIGSTOP lasts up to twice as long).
    #[arg(long, default_value_t = 15.0)]
    pub(crate) lease_s: f64,
    /// Largest growth of the server's resident memory from the first minute to the end
    /// allowed, as a share.
    #[arg(long, default_value_t = 0.10)]
    pub(crate) max_rss_growth: f64,
}

/// One agent's way to the server: a loopback proxy that can be cut (a partition) and healed.
struct Link {
    port: u16,
    cut: Arc<AtomicBool>,
}

impl Link {
    fn open(upstream: SocketAddr) -> anyhow::Result<Link> {
        let listener = TcpListener::bind("127.0.0.1:0").context("binding a loopback proxy")?;
        let port = listener.local_addr()?.port();
        let cut = Arc::new(AtomicBool::new(false));
        let c = cut.clone();
        std::thread::Builder::new().name(format!("proxy-{port}")).spawn(move || {
            for stream in listener.incoming().flatten() {
                // While partitioned, a new connection is dropped at once (the agent retries).
                if c.load(Ordering::Relaxed) {
                    continue;
                }
                let Ok(up) = TcpStream::connect(upstream) else { continue };
                let (Ok(down2), Ok(up2)) = (stream.try_clone(), up.try_clone()) else { continue };
                let (c1, c2) = (c.clone(), c.clone());
                let _a = std::thread::Builder::new().spawn(move || pump(stream, up, &c1));
                let _b = std::thread::Builder::new().spawn(move || pump(up2, down2, &c2));
            }
        })?;
        Ok(Link { port, cut })
    }
}

/// Moves bytes from `from` to `to` until either closes; while `cut`, moves nothing (the bytes
/// wait in the kernel's buffers, as in a partition).
fn pump(mut from: TcpStream, mut to: TcpStream, cut: &AtomicBool) {
    let _ = from.set_read_timeout(Some(Duration::from_millis(50)));
    let mut buf = vec![0u8; 64 * 1024];
    loop {
        if cut.load(Ordering::Relaxed) {
            std::thread::sleep(Duration::from_millis(20));
            continue;
        }
        match from.read(&mut buf) {
            Ok(0) => break,
            Ok(n) => {
                if to.write_all(&buf[..n]).is_err() {
                    break;
                }
            }
            Err(e) if matches!(e.kind(), std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut) => {}
            Err(_) => break,
        }
    }
    let _ = from.shutdown(Shutdown::Both);
    let _ = to.shutdown(Shutdown::Both);
}

/// One agent place: its link, and the process in it now (if any).
struct Slot {
    link: Link,
    agent: Option<(String, Child)>,
    stopped: bool,
}

/// What the chaos did, by kind.
#[derive(Debug, Default)]
struct Events {
    joins: u64,
    leaves: u64,
    kills: u64,
    stops: u64,
    partitions: u64,
}

/// Something to undo or do later: at `at`, in slot `slot`.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Later {
    Continue,
    Heal,
    Join,
}

fn signal(pid: u32, sig: &str) -> bool {
    // `kill` of the shell: on every Unix, no library needed.
    Command::new("sh")
        .args(["-c", &format!("kill -s {sig} {pid}")])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .status()
        .is_ok_and(|s| s.success())
}

/// A process's resident memory, bytes: all of it, its anonymous part (the heap, stacks) and its
/// file-backed part (the binary's code and data as it is read in, mapped files).
#[derive(Debug, Clone, Copy)]
struct Resident {
    total: u64,
    anonymous: u64,
    file: u64,
}

/// The resident memory of process `pid` (Linux: `/proc/PID/status`).
fn resident(pid: u32) -> Option<Resident> {
    let text = std::fs::read_to_string(format!("/proc/{pid}/status")).ok()?;
    let kb = |key: &str| -> Option<u64> {
        let line = text.lines().find(|l| l.starts_with(key))?;
        line.split_whitespace().nth(1)?.parse::<u64>().ok().map(|k| k * 1024)
    };
    Some(Resident { total: kb("VmRSS:")?, anonymous: kb("RssAnon:").unwrap_or(0), file: kb("RssFile:").unwrap_or(0) })
}

fn mib(bytes: u64) -> String {
    format!("{:.1} MiB", bytes as f64 / (1024.0 * 1024.0))
}

fn memory(r: Option<Resident>) -> String {
    r.map_or_else(
        || "unknown".to_owned(),
        |r| format!("{} (anonymous {}, file-backed {})", mib(r.total), mib(r.anonymous), mib(r.file)),
    )
}

/// The `pushoff-agent` beside this binary, else the one on the PATH.
fn default_agent_binary() -> PathBuf {
    let name = format!("pushoff-agent{}", std::env::consts::EXE_SUFFIX);
    std::env::current_exe()
        .ok()
        .and_then(|exe| exe.parent().map(|d| d.join(&name)))
        .filter(|p| p.is_file())
        .unwrap_or_else(|| PathBuf::from(name))
}

fn status(session: &zenoh::Session) -> Option<ServerStatus> {
    let replies = session.get(keys::status_key("pushoff")).timeout(Duration::from_secs(2)).wait().ok()?;
    let reply = replies.recv().ok()?;
    ServerStatus::from_json(&reply.result().ok()?.payload().to_bytes()).ok()
}

fn spawn_logged(binary: &Path, args: &[String], log: &Path) -> anyhow::Result<Child> {
    let file = std::fs::File::create(log).with_context(|| log.display().to_string())?;
    let err = file.try_clone()?;
    Command::new(binary)
        .args(args)
        .env("RUST_LOG", std::env::var("RUST_LOG").unwrap_or_else(|_| "warn,pushoff_server=info,zenoh=error".into()))
        .stdout(file)
        .stderr(err)
        .spawn()
        .with_context(|| format!("starting {}", binary.display()))
}

pub(crate) fn soak(args: &SoakArgs) -> anyhow::Result<()> {
    anyhow::ensure!(
        args.minutes.is_finite() && args.minutes > 0.0 && args.minutes <= 7.0 * 24.0 * 60.0,
        "--minutes {}: expected more than 0, at most a week",
        args.minutes
    );
    anyhow::ensure!((1..=64).contains(&args.agents), "--agents {}: expected 1 to 64", args.agents);
    args.budget.stopping()?;
    anyhow::ensure!(
        args.lease_s.is_finite() && args.lease_s >= 1.0,
        "--lease-s {}: expected at least 1 second",
        args.lease_s
    );
    anyhow::ensure!(
        args.max_rss_growth.is_finite() && args.max_rss_growth >= 0.0,
        "--max-rss-growth {}: expected a share, 0 or more",
        args.max_rss_growth
    );
    super::prepare_out(&args.out)?;
    let agent_binary = args.agent_binary.clone().unwrap_or_else(default_agent_binary);
    let server_binary = std::env::current_exe().context("finding this binary")?;
    let skills = args.out.join("skills.json");
    std::fs::write(&skills, pushoff_sim::shipped::DEFAULT_LIBRARY_JSON)?;
    let mut plan: Vec<String> = vec!["--skills".into(), skills.display().to_string()];
    plan.extend(["--robots".into(), args.robots.clone(), "--max-evals".into(), args.budget.max_evals.to_string()]);
    plan.extend(["--seed".into(), args.seed.to_string()]);
    if let Some(c) = &args.conditions {
        plan.extend(["--conditions".into(), c.clone()]);
    }
    let port = pushoff_proto::net::free_local_port()?;
    let endpoint = format!("tcp/127.0.0.1:{port}");
    let run_out = args.out.join("run");
    let mut server_args: Vec<String> = vec!["run".into(), "--listen".into(), endpoint.clone()];
    server_args.extend(["--local-agents".into(), "0".into(), "--lease-s".into(), args.lease_s.to_string()]);
    server_args.extend(["--out".into(), run_out.display().to_string()]);
    server_args.extend(plan.iter().cloned());
    let mut server = spawn_logged(&server_binary, &server_args, &args.out.join("server.log"))?;
    let started = Instant::now();
    let probe = CommonArgs {
        connect: vec![endpoint.clone()],
        mode: Some("client".into()),
        prefix: "pushoff".into(),
        ..CommonArgs::default()
    };
    let session = probe.open_waiting()?;
    let deadline = Instant::now() + Duration::from_secs(120);
    while status(&session).is_none() {
        if let Ok(Some(exit)) = server.try_wait() {
            anyhow::bail!("the server exited ({exit}) before it served: see {}", args.out.join("server.log").display());
        }
        anyhow::ensure!(Instant::now() < deadline, "the server did not answer its status within 120 s");
        std::thread::sleep(Duration::from_millis(200));
    }
    outln!(
        "soak: server {} on {endpoint}; {} agents ({}), each through its own proxy; chaos for {} min, seed {}",
        server.id(),
        args.agents,
        agent_binary.display(),
        args.minutes,
        args.seed
    );
    let upstream: SocketAddr = format!("127.0.0.1:{port}").parse()?;
    let agents_dir = args.out.join("agents");
    std::fs::create_dir_all(&agents_dir)?;
    let mut slots = Vec::with_capacity(args.agents);
    for _ in 0..args.agents {
        slots.push(Slot { link: Link::open(upstream)?, agent: None, stopped: false });
    }
    let mut next_id = 0u64;
    let mut events = Events::default();
    let mut join = |slot: &mut Slot, events: &mut Events| -> anyhow::Result<()> {
        next_id += 1;
        let id = format!("soak-{next_id}");
        let a: Vec<String> =
            ["run", "--connect", &format!("tcp/127.0.0.1:{}", slot.link.port), "--id", &id, "--workers", "1"]
                .iter()
                .map(|s| (*s).to_owned())
                .collect();
        let child = spawn_logged(&agent_binary, &a, &agents_dir.join(format!("{id}.log")))?;
        slot.agent = Some((id, child));
        slot.stopped = false;
        events.joins += 1;
        Ok(())
    };
    for slot in &mut slots {
        join(slot, &mut events)?;
    }
    let mut rng = Rng::derive(args.seed, 0x50AC);
    let mut later: Vec<(Instant, usize, Later)> = Vec::new();
    let chaos = Duration::from_secs_f64(args.minutes * 60.0);
    let mut rss_first_minute = None;
    let mut next_event = Instant::now() + Duration::from_secs_f64(rng.range(1.0, 4.0));
    let mut last_line = Instant::now();
    while started.elapsed() < chaos {
        if let Ok(Some(exit)) = server.try_wait() {
            anyhow::bail!("the server exited ({exit}) during the soak: see {}", args.out.join("server.log").display());
        }
        if rss_first_minute.is_none() && started.elapsed() >= Duration::from_secs(60) {
            rss_first_minute = resident(server.id());
            outln!("soak: server resident memory after the first minute: {}", memory(rss_first_minute));
        }
        let now = Instant::now();
        let (due, kept): (Vec<_>, Vec<_>) = later.drain(..).partition(|(at, _, _)| *at <= now);
        later = kept;
        for (_, k, what) in due {
            let slot = &mut slots[k];
            match what {
                Later::Continue => {
                    if let Some((_, child)) = &slot.agent {
                        signal(child.id(), "CONT");
                    }
                    slot.stopped = false;
                }
                Later::Heal => slot.link.cut.store(false, Ordering::Relaxed),
                Later::Join => join(slot, &mut events)?,
            }
        }
        if now >= next_event {
            next_event = now + Duration::from_secs_f64(rng.range(1.5, 5.0));
            let k = (rng.next_u64() % slots.len() as u64) as usize;
            let busy = later.iter().any(|(_, s, _)| *s == k);
            let pick = rng.uniform();
            let slot = &mut slots[k];
            if !busy && let Some((id, child)) = slot.agent.as_mut() {
                let id = id.clone();
                if pick < 0.25 {
                    let _ = child.kill();
                    let _ = child.wait();
                    outln!("soak: kill -9 {id}");
                    events.kills += 1;
                    slot.agent = None;
                    later.push((now + Duration::from_secs_f64(rng.range(1.0, 5.0)), k, Later::Join));
                } else if pick < 0.45 {
                    signal(child.id(), "TERM");
                    let _ = child.wait();
                    outln!("soak: {id} leaves (SIGTERM: it finishes the trials in hand)");
                    events.leaves += 1;
                    slot.agent = None;
                    later.push((now + Duration::from_secs_f64(rng.range(1.0, 5.0)), k, Later::Join));
                } else if pick < 0.7 {
                    // Sometimes past the lease: its trial goes to another agent, its late outcome
                    // is a duplicate.
                    let s = rng.range(1.0, 2.0 * args.lease_s);
                    signal(child.id(), "STOP");
                    slot.stopped = true;
                    outln!("soak: SIGSTOP {id} for {s:.1} s");
                    events.stops += 1;
                    later.push((now + Duration::from_secs_f64(s), k, Later::Continue));
                } else {
                    // Sometimes past Zenoh's 10 s lease: the server loses the agent's token.
                    let s = rng.range(1.0, 25.0);
                    slot.link.cut.store(true, Ordering::Relaxed);
                    outln!("soak: {id} loses its network for {s:.1} s");
                    events.partitions += 1;
                    later.push((now + Duration::from_secs_f64(s), k, Later::Heal));
                }
            }
        }
        if last_line.elapsed() >= Duration::from_secs(30)
            && let Some(s) = status(&session)
        {
            outln!(
                "soak: {:.1} min: {}/{} campaigns done, {} rollouts, {} agents up, {} queued, {} leased; server resident {}",
                started.elapsed().as_secs_f64() / 60.0,
                s.campaigns_done,
                s.campaigns,
                s.evaluations,
                s.agents.len(),
                s.queued,
                s.leased,
                memory(resident(server.id()))
            );
            last_line = Instant::now();
        }
        std::thread::sleep(Duration::from_millis(50));
    }
    // Heal everything and let the run complete.
    for (k, slot) in slots.iter_mut().enumerate() {
        slot.link.cut.store(false, Ordering::Relaxed);
        if slot.stopped
            && let Some((_, child)) = &slot.agent
        {
            signal(child.id(), "CONT");
            slot.stopped = false;
        }
        if slot.agent.is_none() {
            join(slot, &mut events)?;
        }
        later.retain(|(_, s, _)| *s != k);
    }
    outln!(
        "soak: chaos over after {:.1} min; every agent healed, waiting for the run to complete",
        started.elapsed().as_secs_f64() / 60.0
    );
    let summary_path = run_out.join("run-summary.json");
    let wait_until = Instant::now() + Duration::from_secs(3600);
    let summary = loop {
        if let Some(s) = std::fs::read(&summary_path).ok().and_then(|b| RunSummary::from_json(&b).ok()) {
            break s;
        }
        if let Ok(Some(exit)) = server.try_wait() {
            anyhow::bail!("the server exited ({exit}) before the run completed");
        }
        anyhow::ensure!(Instant::now() < wait_until, "the run did not complete within an hour of the chaos");
        std::thread::sleep(Duration::from_millis(500));
    };
    let rss_end = resident(server.id());
    let end = status(&session);
    for slot in &mut slots {
        if let Some((_, mut child)) = slot.agent.take() {
            signal(child.id(), "TERM");
            let _ = child.wait();
        }
    }
    signal(server.id(), "TERM");
    let _ = server.wait();
    let wall_min = started.elapsed().as_secs_f64() / 60.0;
    // The same plan offline.
    let offline = args.out.join("offline");
    let mut o: Vec<String> = vec!["optimize".into(), "--out".into(), offline.display().to_string()];
    o.extend(plan.iter().cloned());
    outln!("soak: the run completed; offline optimize of the same plan for the comparison ...");
    let done = Command::new(&server_binary).args(&o).stdout(Stdio::null()).stderr(Stdio::piped()).output()?;
    anyhow::ensure!(done.status.success(), "offline optimize failed: {}", String::from_utf8_lossy(&done.stderr));
    let same = std::fs::read(run_out.join("table3.csv"))? == std::fs::read(offline.join("table3.csv"))?;
    let t = &summary.trials;
    let refused = t.rejected.total() + end.as_ref().map_or(0, |s| s.leases_refused);
    outln!(
        "soak: {wall_min:.1} min, {} agent places, seed {}: {} joins, {} leaves, {} kill -9, {} SIGSTOP/SIGCONT, {} network losses",
        args.agents,
        args.seed,
        events.joins,
        events.leaves,
        events.kills,
        events.stops,
        events.partitions
    );
    outln!(
        "soak: trials issued {}, completed {}, re-issued {}, duplicates {}, refused {refused} (outcomes {}, lease requests {}), lost {}",
        t.issued,
        t.completed,
        t.reissued,
        t.duplicates,
        t.rejected.total(),
        end.as_ref().map_or(0, |s| s.leases_refused),
        t.lost
    );
    let growth = match (rss_first_minute, rss_end) {
        (Some(a), Some(b)) if a.total > 0 => Some(b.total as f64 / a.total as f64 - 1.0),
        _ => None,
    };
    outln!(
        "soak: server resident memory {} after the first minute, {} at the end{}",
        memory(rss_first_minute),
        memory(rss_end),
        growth.map_or_else(String::new, |g| format!(" ({:+.1} %)", 100.0 * g))
    );
    outln!(
        "soak: table3.csv {} offline optimize ({} and {})",
        if same { "equals" } else { "DIFFERS from" },
        run_out.join("table3.csv").display(),
        offline.join("table3.csv").display()
    );
    anyhow::ensure!(t.lost == 0, "{} trials lost", t.lost);
    anyhow::ensure!(same, "the soaked run's table3.csv differs from offline optimize");
    if let Some(g) = growth {
        anyhow::ensure!(
            g <= args.max_rss_growth,
            "the server's resident memory grew {:.1} % (more than --max-rss-growth {})",
            100.0 * g,
            args.max_rss_growth
        );
    }
    Ok(())
}
