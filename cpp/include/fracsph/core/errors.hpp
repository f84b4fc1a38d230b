#pragma once
// Error types shared by the core, the executable and the Python module.
//
// CaseError: bad input, raised before step 0 and before anything is written. It names the key,
// the offending value and the allowed range so the user can fix the case without reading code.
// SimulationError: a run-time guard tripped (NaN, particle left the domain, dt below its floor).
// It carries one greppable line: kind, rank, step, time, particle id, field, value.
#include <cstdint>
#include <stdexcept>
#include <string>

namespace fracsph {

class CaseError : public std::runtime_error {
public:
  CaseError(std::string key, std::string value, std::string allowed, const std::string& message)
      : std::runtime_error(message), key_(std::move(key)), value_(std::move(value)), allowed_(std::move(allowed)) {}
  explicit CaseError(const std::string& message) : std::runtime_error(message) {}
  const std::string& key() const { return key_; }
  const std::string& value() const { return value_; }
  const std::string& allowed() const { return allowed_; }

private:
  std::string key_, value_, allowed_;
};

struct GuardReport {
  std::string kind;  // nonfinite, left-domain, too-fast, dt-floor, inside-wall, collapse
  int rank = 0;
  std::int64_t step = 0;
  double time = 0.0;
  std::uint64_t particle_id = 0;
  std::string field;
  double value = 0.0;
  std::string detail;
  std::string line() const;  // "FRACSPH-ERROR kind=... rank=... step=... ..."
};

class SimulationError : public std::runtime_error {
public:
  explicit SimulationError(GuardReport report) : std::runtime_error(report.line()), report_(std::move(report)) {}
  const GuardReport& report() const { return report_; }

private:
  GuardReport report_;
};

}  // namespace fracsph
