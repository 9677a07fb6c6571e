// SVG plot of a track's per-step objective and time, written by hand (two polylines with axes:
// no plotting library is worth a dependency for this).
#include "ffit/extend/plot.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <sstream>
#include <vector>

namespace ffit {
namespace {

std::string number(double x) {
  char text[32];
  std::snprintf(text, sizeof text, "%.3g", x);
  return text;
}

std::string escape(const std::string& s) {
  std::string out;
  for (char c : s) {
    if (c == '<')
      out += "&lt;";
    else if (c == '>')
      out += "&gt;";
    else if (c == '&')
      out += "&amp;";
    else if (c == '"')
      out += "&quot;";
    else
      out += c;
  }
  return out;
}

// One panel: y over the step index in the box (x0, y0, width, height), with ticks at 0, max/2, max.
void panel(std::ostringstream& svg, const std::vector<double>& y, double limit, const std::string& label,
           const std::string& colour, double x0, double y0, double width, double height) {
  double top = 0;
  for (double v : y) top = std::max(top, v);
  // a gate far above the values (--gate 1e308) is named at the top rather than drawn off scale
  const bool gate_drawn = limit > 0 && (!(top > 0) || limit <= 10 * top);
  if (gate_drawn) top = std::max(top, limit);
  if (!(top > 0) || !std::isfinite(top)) top = 1;
  top = std::min(top, 1e300) * 1.1;
  const double n = static_cast<double>(std::max<std::size_t>(y.size(), 2) - 1);
  auto X = [&](double i) { return x0 + width * i / n; };
  auto Y = [&](double v) { return y0 + height * (1 - v / top); };
  svg << "<rect x='" << x0 << "' y='" << y0 << "' width='" << width << "' height='" << height
      << "' fill='none' stroke='#888'/>\n";
  for (double f : {0.0, 0.5, 1.0}) {
    svg << "<text x='" << x0 - 6 << "' y='" << Y(f * top / 1.1) + 4 << "' font-size='11' text-anchor='end'>"
        << number(f * top / 1.1) << "</text>\n";
    svg << "<line x1='" << x0 << "' y1='" << Y(f * top / 1.1) << "' x2='" << x0 + width << "' y2='" << Y(f * top / 1.1)
        << "' stroke='#ddd'/>\n";
  }
  svg << "<text x='" << x0 + 4 << "' y='" << y0 + 14 << "' font-size='12'>" << escape(label) << "</text>\n";
  if (limit > 0 && !gate_drawn)
    svg << "<text x='" << x0 + width - 4 << "' y='" << y0 + 14 << "' font-size='11' text-anchor='end' fill='#c00'>gate "
        << number(limit) << " (above the plot)</text>\n";
  if (gate_drawn)
    svg << "<line x1='" << x0 << "' y1='" << Y(limit) << "' x2='" << x0 + width << "' y2='" << Y(limit)
        << "' stroke='#c00' stroke-dasharray='6,4'/><text x='" << x0 + width - 4 << "' y='" << Y(limit) - 4
        << "' font-size='11' text-anchor='end' fill='#c00'>gate " << number(limit) << "</text>\n";
  svg << "<polyline fill='none' stroke='" << colour << "' stroke-width='1.5' points='";
  for (std::size_t i = 0; i < y.size(); ++i) svg << X(static_cast<double>(i)) << ',' << Y(y[i]) << ' ';
  svg << "'/>\n";
  for (std::size_t i = 0; i < y.size(); ++i)
    svg << "<circle cx='" << X(static_cast<double>(i)) << "' cy='" << Y(y[i]) << "' r='2' fill='" << colour << "'/>\n";
}

} // namespace

std::string steps_svg(const Track& track, const std::string& title) {
  std::vector<double> objective, ms;
  for (const TrackStep& s : track.steps) {
    objective.push_back(s.objective);
    ms.push_back(1e3 * s.time_s);
  }
  const double W = 760, H = 520, left = 70, width = 660, height = 190;
  std::ostringstream svg;
  svg << "<svg xmlns='http://www.w3.org/2000/svg' width='" << W << "' height='" << H << "' viewBox='0 0 " << W << ' '
      << H << "' font-family='sans-serif'>\n<rect width='100%' height='100%' fill='white'/>\n";
  std::string heading = title.empty() ? std::string("ffit extend") : title;
  heading += ": " + std::to_string(track.steps.size()) + " steps, stopped: " + to_string(track.stopped_because);
  if (track.stopped_back != TrackStop::none) heading += " / " + to_string(track.stopped_back);
  svg << "<text x='" << left << "' y='22' font-size='14'>" << escape(heading) << "</text>\n";
  panel(svg, objective, track.gate, "objective (mean capped |distance|, data units)", "#1f5fbf", left, 36, width,
        height);
  panel(svg, ms, 0, "time per step (ms)", "#2a8a2a", left, 36 + height + 40, width, height);
  svg << "<text x='" << left + width / 2 << "' y='" << H - 12
      << "' font-size='12' text-anchor='middle'>step index along the track</text>\n";
  svg << "</svg>\n";
  return svg.str();
}

} // namespace ffit
