// wakesteer-mpc-cost: the MPC's cost for given inputs, one JSON line in, one JSON line out.
//   in : {"wd_deg":265, "ws_mps":10, "ti":0.07, "dt_s":5, "yaw0_deg":[0,0,0],
//         "o":[[0.5,0.5],[0.9,0.2],[0.5,0.5]], "model":"bastankhah-jimenez",
//         "x_m":[...], "y_m":[...], "history_deg":[[...per turbine], ... oldest first]}
//         (dt_s 5, the paper's row, model niayifar-jimenez and no history by default)
//         With "solve": true (o then unused) it runs the MPC's optimisation and returns J_hold, J_opt,
//         o_opt, final_yaw_deg and evaluations instead.
//   out: {"J_joules":..., "power_w":[[...]...], "omega":[[...]...], "yaw_deg":[[...]...]}
//        arrays [turbine][step], k = 1 .. N; power_w unpenalised.
// A bad line gets {"error": "..."} and the next line is read.
#include <nlohmann/json.hpp>

#include <cmath>
#include <cstdio>
#include <iostream>
#include <map>
#include <memory>
#include <string>
#include <tuple>

#include "mpc.hpp"

using nlohmann::json;

namespace {

double number(const json &j, const char *key, double fallback, bool required) {
  if (!j.contains(key)) {
    if (required) throw std::invalid_argument(std::string("missing field '") + key + "'");
    return fallback;
  }
  const json &v = j.at(key);
  if (!v.is_number()) throw std::invalid_argument(std::string("'") + key + "' must be a number");
  const double d = v.get<double>();
  if (!std::isfinite(d)) throw std::invalid_argument(std::string("'") + key + "' is not finite");
  return d;
}

std::vector<double> numbers(const json &j, const char *key) {
  const json &v = j.at(key);
  if (!v.is_array()) throw std::invalid_argument(std::string("'") + key + "' must be a list of numbers");
  std::vector<double> out;
  for (const json &e : v) {
    if (!e.is_number()) throw std::invalid_argument(std::string("'") + key + "' must hold numbers only");
    out.push_back(e.get<double>());
  }
  return out;
}

json rows(const std::vector<double> &flat, int n, int steps) {
  json out = json::array();
  for (int i = 0; i < n; ++i)
    out.push_back(std::vector<double>(flat.begin() + static_cast<long>(i) * steps,
                                      flat.begin() + static_cast<long>(i + 1) * steps));
  return out;
}

json evaluate(const json &in, std::map<std::tuple<std::string, double, std::vector<double>, std::vector<double>>,
                                       std::unique_ptr<ctrl::Mpc>> &cache) {
  if (!in.is_object()) throw std::invalid_argument("a line must be a JSON object");
  ctrl::MpcConfig cfg;
  cfg.model = in.value("model", cfg.model);
  cfg.dt_s = number(in, "dt_s", 5.0, false);
  if (!(cfg.dt_s >= 0.5 && cfg.dt_s <= 100.0)) throw std::invalid_argument("'dt_s' must lie in [0.5, 100]");
  std::vector<double> x = {0.0, 891.5, 1783.0}, y = {0.0, 0.0, 0.0};
  if (in.contains("x_m") || in.contains("y_m")) {
    x = numbers(in, "x_m");
    y = numbers(in, "y_m");
    if (x.size() != y.size()) throw std::invalid_argument("x_m and y_m differ in length");
  }
  const auto key = std::make_tuple(cfg.model, cfg.dt_s, x, y);
  auto it = cache.find(key);
  if (it == cache.end()) it = cache.emplace(key, std::make_unique<ctrl::Mpc>(cfg, x, y)).first;
  ctrl::Mpc &mpc = *it->second;
  const int n = mpc.n_turbines();
  const std::vector<double> yaw0 = numbers(in, "yaw0_deg");
  if (static_cast<int>(yaw0.size()) != n) throw std::invalid_argument("yaw0_deg needs one value per turbine");
  const json &o_json = in.value("solve", false) && !in.contains("o") ? json(std::vector<std::vector<double>>(n, {0.5, 0.5})) : in.at("o");
  if (!o_json.is_array() || static_cast<int>(o_json.size()) != n)
    throw std::invalid_argument("'o' needs one [o1, o2] per turbine");
  std::vector<double> o;
  for (const json &pair : o_json) {
    if (!pair.is_array() || pair.size() != 2 || !pair[0].is_number() || !pair[1].is_number())
      throw std::invalid_argument("'o' entries must be [o1, o2] pairs of numbers");
    o.push_back(pair[0].get<double>());
    o.push_back(pair[1].get<double>());
  }
  mpc.clear_history();
  if (in.contains("history_deg")) {
    for (const json &row : in.at("history_deg")) {
      if (!row.is_array() || static_cast<int>(row.size()) != n) throw std::invalid_argument("history rows need one yaw per turbine");
      std::vector<double> r;
      for (const json &e : row) {
        if (!e.is_number()) throw std::invalid_argument("history values must be numbers");
        r.push_back(e.get<double>());
      }
      if (!mpc.push_history(r.data())) throw std::invalid_argument("history values must be finite");
    }
  }
  const ctrl::Inflow inflow{number(in, "ws_mps", 0, true), number(in, "wd_deg", 0, true), number(in, "ti", 0, true)};
  if (in.value("solve", false)) {  // the MPC's own back-to-front optimisation from hold
    const ctrl::Mpc::Solve s = mpc.solve(inflow, yaw0.data());
    if (!s.ok) throw std::invalid_argument("inputs out of range (ws > 0, 0 <= ti <= 1, |yaw0| <= 90)");
    json o_opt = json::array(), final_yaw = json::array();
    for (int i = 0; i < n; ++i) {
      o_opt.push_back({mpc.plan()[2 * i], mpc.plan()[2 * i + 1]});
      final_yaw.push_back(mpc.planned_yaw_deg(i, mpc.config().horizon_s));
    }
    return json{{"J_hold", s.j_hold}, {"J_opt", s.j_opt}, {"o_opt", o_opt}, {"final_yaw_deg", final_yaw},
                {"evaluations", s.evaluations}};
  }
  double j_value = 0.0;
  ctrl::CostDetail detail;
  if (!mpc.cost(inflow, yaw0.data(), o.data(), &j_value, &detail))
    throw std::invalid_argument("inputs out of range (ws > 0, 0 <= ti <= 1, |yaw0| <= 90, o in [0, 1])");
  return json{{"J_joules", j_value},
              {"power_w", rows(detail.power_w, n, mpc.n_steps())},
              {"omega", rows(detail.omega, n, mpc.n_steps())},
              {"yaw_deg", rows(detail.yaw_deg, n, mpc.n_steps())}};
}

}  // namespace

int main(int argc, char **argv) {
  if (argc > 1) {
    const std::string arg = argv[1];
    if (arg == "--help" || arg == "-h") {
      std::printf("usage: wakesteer-mpc-cost < cases.jsonl\n"
                  "One JSON object a line: wd_deg, ws_mps, ti, yaw0_deg [turbine], o [[o1, o2] per turbine],\n"
                  "optional dt_s (5), model (niayifar-jimenez), x_m / y_m (the paper's row), history_deg\n"
                  "([step][turbine], oldest first). Out: J_joules and power_w / omega / yaw_deg [turbine][step].\n");
      return 0;
    }
    std::fprintf(stderr, "wakesteer-mpc-cost: unknown argument '%s' (see --help)\n", argv[1]);
    return 2;
  }
  std::map<std::tuple<std::string, double, std::vector<double>, std::vector<double>>, std::unique_ptr<ctrl::Mpc>> cache;
  std::string line;
  long lines = 0;
  while (lines < 100000000 && std::getline(std::cin, line)) {
    ++lines;
    if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
    json reply;
    try {
      reply = evaluate(json::parse(line), cache);
    } catch (const std::exception &e) {
      reply = json{{"error", e.what()}};
    }
    std::cout << reply.dump() << "\n" << std::flush;
  }
  return 0;
}
