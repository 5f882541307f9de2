// Throttled progress lines on stderr: "label  123/1000  12.3 it/s  ETA 1m12s  extra".
#include "core/progress.h"

#include <cstdio>

#include <fmt/format.h>

namespace muvla::core {

std::string FormatDuration(double seconds) {
  if (!(seconds >= 0.0)) return "?";
  if (seconds < 60.0) return fmt::format("{:.0f}s", seconds);
  int64_t s = int64_t(seconds + 0.5);
  if (s < 3600) return fmt::format("{}m{:02d}s", s / 60, int(s % 60));
  return fmt::format("{}h{:02d}m", s / 3600, int((s % 3600) / 60));
}

Progress::Progress(std::string label, int64_t total, double interval_s, int64_t first)
    : label_(std::move(label)),
      total_(total),
      interval_s_(interval_s),
      first_(first),
      start_(std::chrono::steady_clock::now()),
      last_print_(start_) {}

double Progress::ElapsedSeconds() const {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
}

void Progress::Update(int64_t done, const std::string& extra) {
  auto now = std::chrono::steady_clock::now();
  double since = std::chrono::duration<double>(now - last_print_).count();
  if (printed_ && since < interval_s_) return;
  if (!printed_ && ElapsedSeconds() < interval_s_) return;
  Print(done, extra, false);
}

void Progress::Finish(const std::string& extra) { Print(total_, extra, true); }

void Progress::Print(int64_t done, const std::string& extra, bool final_line) {
  last_print_ = std::chrono::steady_clock::now();
  printed_ = true;
  double elapsed = ElapsedSeconds();
  double rate = elapsed > 0.0 ? double(done - first_) / elapsed : 0.0;
  std::string line = fmt::format("{}  {}/{}  {:.1f} it/s", label_, done, total_, rate);
  if (final_line) {
    line += "  done in " + FormatDuration(elapsed);
  } else if (rate > 0.0 && total_ > done) {
    line += "  ETA " + FormatDuration(double(total_ - done) / rate);
  }
  if (!extra.empty()) line += "  " + extra;
  line += '\n';
  std::fwrite(line.data(), 1, line.size(), stderr);
  std::fflush(stderr);
}

}  // namespace muvla::core
