//! `comeback sim` without `--headless`: the mission on its control-loop
//! thread, paced to `--speed` times real time, and the ground station
//! served beside it. Prints `console: http://HOST:PORT/?token=TOKEN` once
//! listening; keeps serving after the mission ends, until Ctrl-C.

use crate::sim_cmd::{print_summary, SimArgs};
use crate::Exit;
use axum::serve::ListenerExt;
use backend::live;
use backend::{app, AppState};
use rover::controller::config::RoverConfig;
use rover::mission::{MissionCommand, SimOptions};
use rover::sim::Scenario;
use std::io::Write;
use std::time::Duration;

pub fn serve_sim(scenario: Scenario, config: RoverConfig, args: SimArgs) -> Exit {
    let runtime = match tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
    {
        Ok(r) => r,
        Err(e) => return Exit::BadInput(format!("cannot start the server runtime: {e}")),
    };
    runtime.block_on(serve(scenario, config, args))
}

async fn serve(scenario: Scenario, config: RoverConfig, args: SimArgs) -> Exit {
    let listener = match tokio::net::TcpListener::bind(&args.bind).await {
        Ok(l) => l,
        Err(e) => return Exit::BadInput(format!("--bind {}: {e}", args.bind)),
    };
    let addr = match listener.local_addr() {
        Ok(a) => a,
        Err(e) => return Exit::BadInput(format!("--bind {}: {e}", args.bind)),
    };
    let token = args
        .token
        .clone()
        .unwrap_or_else(backend::api::auth::new_token);
    if !token
        .bytes()
        .all(|b| b.is_ascii_graphic() && b != b';' && b != b',')
        || token.len() < 8
    {
        return Exit::BadInput(
            "--token: use at least 8 printable characters, without ';' or ','".into(),
        );
    }
    let speed = args.speed.unwrap_or(1.0);
    let opts = SimOptions {
        seed: args.seed,
        runs_dir: args.runs_dir.clone(),
        log_level: args.log_level,
        pace: Some(speed),
        progress_every_s: None,
        wait_for_start: args.wait_for_start,
    };
    let (live, handle) = match live::spawn_sim(scenario, config, opts) {
        Ok(v) => v,
        Err(e) => return Exit::BadInput(format!("cannot start the control loop: {e}")),
    };
    let state = AppState::new(
        &token,
        live.clone(),
        args.runs_dir.clone(),
        args.maps_dir.clone(),
        args.web_dir.clone(),
    );
    println!("console: http://{addr}/?token={token}");
    let _ = std::io::stdout().flush();
    eprintln!("comeback: simulating at {speed}x real time; Ctrl-C stops the server");
    let listener = listener.tap_io(|tcp| {
        let _ = tcp.set_nodelay(true);
    });
    let mut run = live.run.clone();
    let json = args.json;
    let runs_dir = args.runs_dir.clone();
    tokio::spawn(async move {
        // Report the end of the mission; the server goes on serving.
        while run.changed().await.is_ok() {
            let summary = run.borrow().summary.clone();
            if let Some(s) = summary {
                let _ = print_summary(&s, json, &runs_dir);
                let _ = std::io::stdout().flush();
                break;
            }
        }
    });
    let server = axum::serve(listener, app(state)).with_graceful_shutdown(async {
        let _ = tokio::signal::ctrl_c().await;
    });
    if let Err(e) = server.await {
        eprintln!("comeback: server error: {e}");
    }
    // Stop the mission and let it flush its log.
    let _ = live.command(MissionCommand::Abort);
    for _ in 0..50 {
        if handle.is_finished() {
            break;
        }
        tokio::time::sleep(Duration::from_millis(40)).await;
    }
    let summary = live.run.borrow().summary.clone();
    match summary {
        Some(s) if s.outcome == "success" => Exit::Success,
        Some(_) => Exit::Failure,
        None => Exit::Failure,
    }
}
