//! A plan request answered: the wire request mapped onto the planner's
//! [`PlanQuery`] (a scenario resolved, the server's caps and the deadline
//! applied), [`Planner::plan_checked`](repose_planner::Planner::plan_checked)
//! called, and its outcome or typed error mapped back to the wire. Nothing here
//! plans.

use std::time::{Duration, Instant};

use repose_planner::graph::Mode;
use repose_planner::math::iso_from_wire;
use repose_planner::motion::Trajectory;
use repose_planner::planner::{End, PlanError as Why};
use repose_planner::scenario::Scenario;
use repose_planner::{PlanOutcome, PlanQuery};
use repose_proto::{self as proto, CriticalPose, PlanError, PlanRequest, PlanResult, PlanStats};

use crate::state::CellState;

fn mode_of(m: proto::Mode) -> Mode {
    match m {
        proto::Mode::RegraspOnly => Mode::RegraspOnly,
        proto::Mode::DroopOnly => Mode::DroopOnly,
        proto::Mode::Combined => Mode::Combined,
    }
}

fn mode_to(m: Mode) -> proto::Mode {
    match m {
        Mode::RegraspOnly => proto::Mode::RegraspOnly,
        Mode::DroopOnly => proto::Mode::DroopOnly,
        Mode::Combined => proto::Mode::Combined,
    }
}

/// The planner's error on the wire, its text unchanged.
fn to_wire(e: Why, request: &PlanRequest) -> PlanError {
    match e {
        Why::UnknownObject { object, known } => PlanError::UnknownObject(object, known.join(", ")),
        Why::NotReady(object) => PlanError::NotReady(object),
        e @ (Why::Scenario(_) | Why::InvalidPose { .. }) => PlanError::InvalidRequest(e.to_string()),
        Why::NotOnTable { end: End::Start, why } => PlanError::StartNotOnTable(why),
        Why::NotOnTable { end: End::Goal, why } => PlanError::GoalNotOnTable(why),
        e @ Why::GoalOutOfRange { .. } => PlanError::GoalOutOfRange(e.to_string()),
        Why::StartUnreachable(why) => PlanError::StartUnreachable(why),
        Why::GoalUnreachable(why) => PlanError::GoalUnreachable(why),
        Why::NoPath { mode, why } => PlanError::NoPath(mode_to(mode), why),
        Why::DeadlineExceeded => PlanError::DeadlineExceeded(request.deadline_ms),
        Why::Motion(e) => PlanError::MotionFailed(e.to_string()),
        Why::Export(e) => PlanError::Internal(e.to_string()),
    }
}

/// The request as a planner query: a scenario's object, poses, mode, lifts and
/// roll, or the request's own; the server's re-search cap and the deadline.
fn query_of(cell: &CellState, r: &PlanRequest, deadline: Instant) -> Result<PlanQuery, PlanError> {
    let mut query = match &r.scenario {
        Some(name) => {
            let scenario = Scenario::builtin(name).map_err(|e| PlanError::InvalidRequest(e.to_string()))?;
            let mut query = cell.planner.scenario_query(&scenario).map_err(|e| match e {
                Why::UnknownObject { object, .. } => PlanError::UnknownObject(object, String::new()),
                e => PlanError::InvalidRequest(e.to_string()),
            })?;
            // Through the wire form, as if the request had carried the poses: a
            // scenario plans the same, to the last bit, however it is asked.
            let wire = |p: &repose_planner::math::Iso| iso_from_wire(&repose_planner::math::iso_to_wire(p));
            (query.start, query.goal) = (wire(&query.start), wire(&query.goal));
            query
        }
        None => {
            for (end, p) in [("start", &r.start), ("goal", &r.goal)] {
                // (Checked on the wire: the planner's pose type normalises it.)
                if let Some(e) = repose_planner::math::wire_pose_error(p) {
                    return Err(PlanError::InvalidRequest(format!("{end}: {e}")));
                }
            }
            PlanQuery {
                mode: mode_of(r.mode),
                lift: r.options.lift,
                strict_roll: r.options.strict_roll,
                ..PlanQuery::new(&r.object, iso_from_wire(&r.start), iso_from_wire(&r.goal))
            }
        }
    };
    query.motion = r.options.motion;
    query.robust = r.options.robust;
    query.max_researches = r.options.max_researches.min(cell.max_researches) as usize;
    query.deadline = Some(deadline);
    Ok(query)
}

/// Plans one request on the current state of its object.
pub fn plan(cell: &CellState, request: &PlanRequest, queued_ms: f64) -> Result<PlanResult, PlanError> {
    let t = Instant::now();
    if request.version != proto::PROTOCOL_VERSION {
        return Err(PlanError::VersionMismatch { server: proto::PROTOCOL_VERSION, request: request.version });
    }
    // The request's deadline, counted from its arrival, within the server's cap.
    let allowed = Duration::from_millis(request.deadline_ms.min(cell.max_deadline_ms) as u64);
    let deadline = t.checked_sub(Duration::from_secs_f64(queued_ms / 1e3)).unwrap_or(t) + allowed;
    let query = query_of(cell, request, deadline)?;
    let verify = query.motion && (request.options.verify || cell.verify_all);
    let mut verify_ms = 0.0;
    let mut check = |tr: &Trajectory| {
        if !verify {
            return Ok(());
        }
        let t = Instant::now();
        let verdict = repose_tools::verify::physics_check(cell.cell(), &query.object, tr);
        verify_ms += t.elapsed().as_secs_f64() * 1e3;
        verdict
    };
    let outcome = cell.planner.plan_checked(&query, &mut check).map_err(|e| to_wire(e, request))?;
    let name = request.scenario.clone().unwrap_or_else(|| "request".into());
    let mut result = result_of(cell, &outcome, &name, &request.options).map_err(|e| to_wire(e, request))?;
    result.stats = PlanStats {
        queued_ms,
        connect_ms: outcome.timings.connect_ms,
        search_ms: outcome.timings.search_ms,
        motion_ms: outcome.timings.motion_ms,
        total_ms: queued_ms + t.elapsed().as_secs_f64() * 1e3,
        researches: outcome.researches as u32,
        verified: verify,
        verify_ms,
    };
    Ok(result)
}

/// The outcome as the wire's result: sequence, critical poses, and the exports
/// the request asked for (stats left for the caller).
fn result_of(
    cell: &CellState,
    outcome: &PlanOutcome,
    name: &str,
    options: &proto::PlanOptions,
) -> Result<PlanResult, Why> {
    let planner = &cell.planner;
    let plan = &outcome.plan;
    let (replay_json, urscript, viewer_html, points, duration_s) = match &outcome.trajectory {
        Some(tr) => {
            let replay = planner.replay(outcome)?;
            // The replay's JSON and the URScript side by side: together they
            // were 1.5 ms of a duck-board plan's reply.
            let (json, script) = rayon::join(
                || serde_json::to_string(&replay),
                || planner.urscript(outcome, &format!("{name}: {} {:?}", outcome.object, plan.primitives())),
            );
            let json = json.map_err(|e| Why::Export(repose_planner::export::ExportError::Json(e)))?;
            let script = script?;
            let viewer = if options.viewer { planner.viewer(outcome, &replay, name)? } else { String::new() };
            (json, script, viewer, tr.points.len() as u32, tr.duration())
        }
        None => (String::new(), String::new(), String::new(), 0, 0.0),
    };
    let (storyboard_svg, graph_svg) =
        if options.pictures { planner.pictures(outcome, name) } else { (String::new(), String::new()) };
    let primitive = |p: repose_planner::graph::Primitive| format!("{p:?}").to_lowercase();
    Ok(PlanResult {
        name: name.into(),
        object: outcome.object.clone(),
        mode: mode_to(plan.mode),
        cost: plan.cost,
        primitives: plan.primitives().into_iter().map(primitive).collect(),
        critical: plan
            .critical()
            .iter()
            .map(|s| CriticalPose {
                primitive: s.primitive.map(primitive).unwrap_or_else(|| "start".into()),
                grasp: s.grasp,
                object: s.object,
            })
            .collect(),
        regrasps: plan.regrasps() as u32,
        droop_runs: plan.droop_runs() as u32,
        points,
        duration_s,
        replay_json,
        urscript,
        storyboard_svg,
        graph_svg,
        viewer_html,
        joint_trajectory: planner.joint_trajectory(outcome),
        steps: planner.repose_steps(outcome),
        robustness: robustness_of(&outcome.robustness),
        stats: PlanStats::default(),
    })
}

/// The planner's robustness on the wire.
pub fn robustness_of(r: &repose_planner::planner::Robustness) -> proto::Robustness {
    proto::Robustness {
        margin: r.margin.value,
        criterion: r.margin.criterion.as_str().into(),
        robust: r.robust,
        level: if r.motion { "motion" } else { "task" }.into(),
    }
}
