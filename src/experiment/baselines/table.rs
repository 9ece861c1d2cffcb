//! The baselines experiment's outputs: the goal figures, `baselines.csv`, `baselines_days.csv`
//! and the report's section with the table of every controller under every judge.

use std::fmt::Write as _;
use std::path::Path;

use super::{BaselineRow, BaselinesFindings, Goal, Run, Stat};
use crate::agent::oracle::OracleConfig;
use crate::experiment::control::{PAPER_BETA, PAPER_THRESHOLD, REALISTIC_DDPG_GAMMA};
use crate::experiment::Settings;

/// The goals of the realistic problem, each with our figure: DDPG's, then those of DDPG from the
/// mpc's demonstrations.
pub(super) fn goals(f: &BaselinesFindings) -> Vec<Goal> {
    let mut goals = goals_of(f, "ddpg", "DDPG", f.ddpg_gap_closed);
    if let Some(closed) = f.ddpgfd_gap_closed {
        goals.extend(goals_of(
            f,
            "ddpgfd",
            "DDPG from the mpc's demonstrations",
            closed,
        ));
    }
    goals
}

/// The goals of the learner of row `name` (`who` in the goal's words), which closes `gap_closed`
/// of the gap from the best rule to the oracle.
fn goals_of(f: &BaselinesFindings, name: &str, who: &str, gap_closed: f64) -> Vec<Goal> {
    let (Some(ddpg), Some(rule)) = (f.row(name), f.row(&f.best_rule)) else {
        return Vec::new();
    };
    let mut goals = Vec::new();
    let saving = -ddpg
        .hvac_vs_rule_pct
        .get(&f.best_rule)
        .copied()
        .unwrap_or(f64::NAN);
    goals.push(Goal {
        goal: format!(
            "{who} uses at least 10 % less HVAC electricity than the best rule ({})",
            f.best_rule
        ),
        measured: format!(
            "{:.0} kWh against {:.0} kWh: {saving:.1} % less",
            ddpg.hvac_kwh.0, rule.hvac_kwh.0
        ),
        holds: saving >= 10.0,
    });
    for judge in &f.judges {
        let (Some(d), Some(r)) = (ddpg.judges.get(judge), rule.judges.get(judge)) else {
            continue;
        };
        let (d, r) = (d.occupied_violation_share.0, r.occupied_violation_share.0);
        goals.push(Goal {
            goal: format!(
                "{who}: occupied violation share under {judge} at most 1 point above the best rule's"
            ),
            measured: format!("{:.1} % against {:.1} %", 100.0 * d, 100.0 * r),
            holds: d <= r + 0.01,
        });
    }
    let humid = ddpg.occupied_humidity_violation_share.0;
    goals.push(Goal {
        goal: format!("{who} holds the humidity limit in at least 99 % of occupied slots"),
        measured: format!("{:.2} % of occupied slots within it", 100.0 * (1.0 - humid)),
        holds: humid <= 0.01,
    });
    goals.push(Goal {
        goal: format!("{who} closes at least 90 % of the gap from the best rule to the tight oracle"),
        measured: format!(
            "{:.0} % (oracle slack: {} of {} test days beaten by a learned policy)",
            100.0 * gap_closed,
            f.slack.days_beaten_by_a_learner,
            f.slack.days
        ),
        holds: gap_closed >= 0.9,
    });
    let others: Vec<&BaselineRow> = ["qlearning", "sarsa", "dqn"]
        .iter()
        .filter_map(|n| f.row(n))
        .collect();
    goals.push(Goal {
        goal: format!("{who}: reward above Q-learning's, SARSA's and DQN's"),
        measured: std::iter::once(ddpg)
            .chain(others.iter().copied())
            .map(|r| format!("{} {:.2}", r.agent, r.mean_reward.0))
            .collect::<Vec<_>>()
            .join(", "),
        holds: others.iter().all(|r| ddpg.mean_reward.0 > r.mean_reward.0),
    });
    goals
}

/// `baselines.csv` (one line per run) and `baselines_days.csv` (each run's reward per test day).
pub(super) fn write_csv(dir: &Path, runs: &[Run]) -> anyhow::Result<()> {
    let judges: Vec<String> = runs
        .first()
        .map(|r| r.metrics.judges.keys().cloned().collect())
        .unwrap_or_default();
    let mut csv = String::from(
        "agent,seed,mean_reward,hvac_kwh,occupied_violation_share,occupied_humidity_violation_share,\
         mean_rh_in_pct,max_rh_in_pct,mean_humidity_ratio",
    );
    for j in &judges {
        let _ = write!(csv, ",{j}_occupied_violation_share,{j}_mean_ppd");
    }
    csv.push('\n');
    for r in runs {
        let m = &r.metrics;
        let _ = write!(
            csv,
            "{},{},{:.6},{:.4},{:.6},{:.6},{:.3},{:.3},{:.6}",
            r.name,
            r.seed.map_or_else(String::new, |s| s.to_string()),
            m.mean_reward,
            m.hvac_kwh,
            m.occupied_violation_share,
            m.occupied_humidity_violation_share,
            m.mean_rh_in_pct,
            m.max_rh_in_pct,
            m.mean_humidity_ratio
        );
        for j in &judges {
            let k = m.judges.get(j).cloned().unwrap_or_default();
            let _ = write!(csv, ",{:.6},{:.4}", k.occupied_violation_share, k.mean_ppd);
        }
        csv.push('\n');
    }
    std::fs::write(dir.join("baselines.csv"), csv)?;
    let label = |r: &Run| {
        r.seed
            .map_or_else(|| r.name.to_owned(), |s| format!("{}-seed{s}", r.name))
    };
    let mut days = format!(
        "test_day,{}\n",
        runs.iter().map(label).collect::<Vec<_>>().join(",")
    );
    let n = runs.first().map_or(0, |r| r.day_rewards.len());
    for i in 0..n {
        let _ = writeln!(
            days,
            "{i},{}",
            runs.iter()
                .map(|r| format!("{:.6}", r.day_rewards[i]))
                .collect::<Vec<_>>()
                .join(",")
        );
    }
    std::fs::write(dir.join("baselines_days.csv"), days)?;
    Ok(())
}

/// The report's section: the table under every judge, the oracle's slack and the goals.
pub(super) fn markdown(
    settings: &Settings,
    oracle: &OracleConfig,
    f: &BaselinesFindings,
    day: Option<&str>,
) -> String {
    let mut md = format!(
        "The realistic problem: comfort counted only in occupied slots (pre-cooling allowed), the hour of day\
         , the occupancy and the working day beside the four state variables for every learner{}, and an HVAC \
         switch in every learner's action (off below 0, as `setback` turns it off), β = {PAPER_BETA}, D = \
         {PAPER_THRESHOLD}{}, Φ `{}`, the humidity limit of the problem (humidity ratio ≤ 0.012 kg/kg and RH ≤ \
         65 % in occupied slots) in the reward (weight {}) and clamping every humidity set-point, as the \
         service's safety layer does. `setback` is the occupancy schedule with set-back or off and optimal \
         start, tuned like `best-fixed`. Each learner trained on {} hours with seeds {:?} (DDPG with the tuned \
         settings of the realistic problem: final exploration noise σ 0.05, three updates per slot, γ \
         {REALISTIC_DDPG_GAMMA}); every controller scored on the same \
         {} test days. `best-fixed` is the constant pair with the best reward on 36 training days within the \
         humidity limit. The oracle plans on simulator clones with perfect knowledge: each test day it starts \
         from the best of every other run's commands that day (the HVAC off included) and of a constant grid, and improves it by \
         receding-horizon CEM (horizon {}, population {}, {} iterations) scored to the end of the day. \
         The mpc is the same planner as a building could run it, with a perfect model and weather forecast \
         but without foresight of the occupants: it knows those present now, as an occupancy sensor does, \
         and of those to come only the schedule, so it scores each plan as its mean over {} futures of \
         occupants drawn from the schedule, and starts each day from the rules' commands (they follow the \
         schedule) and the grid. `ddpgfd` is DDPG with the same settings started from that planner's days \
         on its own training days ({} futures a plan, warm-started from `setback`; DDPG from demonstrations, \
         after Vecerik et al. 2017): they fill a buffer of their own that experience never overwrites, a \
         quarter of every mini-batch is drawn from it, the actor is pulled towards a demonstrated action \
         wherever the critic values it above its own, and the updates of {} slots on them alone come before the first. \
         Under `pmv` a slot is also uncomfortable when its humidity ratio is beyond the ASHRAE 55 bound. \
         Mean ± standard deviation over seeds.\n\n",
        if settings.radiant_feature {
            " (and the mean radiant temperature for DDPG and DQN; a tabular learner's table, binned on \
             every dimension, cannot take another)"
        } else {
            ""
        },
        crate::experiment::comfort_weight_clause(settings),
        settings.comfort.name(),
        settings.humidity_weight,
        settings.scale.realistic_train_hours,
        settings.scale.seeds,
        f.slack.days,
        oracle.horizon,
        oracle.population,
        oracle.iterations,
        settings.scale.mpc_futures,
        crate::train::demonstrations::FUTURES,
        crate::train::demonstrations::PRETRAIN_SLOTS,
    );
    let pm = |(m, s): Stat, digits: usize| format!("{m:.digits$} ± {s:.digits$}");
    let pct = |(m, s): Stat| format!("{:.1} ± {:.1} %", 100.0 * m, 100.0 * s);
    let rules: Vec<&BaselineRow> = f.rows.iter().filter(|r| r.rule).collect();
    let mut header = String::from("| controller | reward per day | HVAC (kWh) |");
    let mut rule_line = String::from("|---|---|---|");
    for r in &rules {
        let _ = write!(header, " vs {} |", r.agent);
        rule_line.push_str("---|");
    }
    header.push_str(" occupied violations (Φ) |");
    rule_line.push_str("---|");
    for j in &f.judges {
        let _ = write!(header, " occupied violations ({j}) | mean PPD ({j}) |");
        rule_line.push_str("---|---|");
    }
    header.push_str(" occupied humidity violations | mean RH | max RH |");
    rule_line.push_str("---|---|---|");
    let _ = writeln!(md, "{header}\n{rule_line}");
    for r in &f.rows {
        let name = match &r.parameters {
            Some(p) => format!("{} ({p})", r.agent),
            None => r.agent.clone(),
        };
        let _ = write!(
            md,
            "| {name} | {} | {} |",
            pm(r.mean_reward, 2),
            pm(r.hvac_kwh, 0)
        );
        for rule in &rules {
            let _ = write!(
                md,
                " {:+.1} % |",
                r.hvac_vs_rule_pct.get(&rule.agent).copied().unwrap_or(f64::NAN)
            );
        }
        let _ = write!(md, " {} |", pct(r.occupied_violation_share));
        for j in &f.judges {
            match r.judges.get(j) {
                Some(k) => {
                    let _ = write!(
                        md,
                        " {} | {} |",
                        pct(k.occupied_violation_share),
                        pm(k.mean_ppd, 1)
                    );
                }
                None => md.push_str(" — | — |"),
            }
        }
        let _ = writeln!(
            md,
            " {} | {} % | {} % |",
            pct(r.occupied_humidity_violation_share),
            pm(r.mean_rh_in_pct, 1),
            pm(r.max_rh_in_pct, 1)
        );
    }
    let s = &f.slack;
    let mpc = match (f.mpc_gap_closed, f.ddpg_gap_closed_to_mpc) {
        (Some(m), Some(d)) => format!(
            " The mpc closes {:.0} % of that gap: the other {:.0} % is what the oracle's foresight of the \
             occupants to come is worth. DDPG closes {:.0} % of the gap from the best rule to the mpc.",
            100.0 * m,
            100.0 * (1.0 - m),
            100.0 * d
        ),
        _ => String::new(),
    };
    let mpc = match f.ddpgfd_gap_closed {
        Some(t) => format!(
            "{mpc} DDPG from the mpc's demonstrations (`ddpgfd`) closes {:.0} % of the gap to the oracle.",
            100.0 * t
        ),
        None => mpc,
    };
    let _ = write!(
        md,
        "\nThe best rule on the test days is `{}`; DDPG closes {:.0} % of the reward gap from it to the \
         oracle.{mpc} Oracle slack per test day (its reward minus the best other run's, every seed): min {:.3}, \
         mean {:.3}, max {:.3}; {} of {} days beaten by a learned policy, {} by any controller; its search \
         improved on the best warm start on {} days.\n\n| goal | measured | holds |\n|---|---|---|\n",
        f.best_rule,
        100.0 * f.ddpg_gap_closed,
        s.min,
        s.mean,
        s.max,
        s.days_beaten_by_a_learner,
        s.days,
        s.days_beaten,
        s.days_improved,
    );
    for g in &f.goals {
        let _ = writeln!(
            md,
            "| {} | {} | {} |",
            g.goal,
            g.measured,
            if g.holds { "yes" } else { "no" }
        );
    }
    if let Some(day) = day {
        md.push('\n');
        md.push_str(day);
    }
    md.push_str(
        "\nData: [`baselines/baselines.csv`](baselines/baselines.csv), \
         [`baselines/baselines_days.csv`](baselines/baselines_days.csv).\n",
    );
    md
}
