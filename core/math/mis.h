#pragma once
/// Multiple importance sampling weights (Veach 1997, sec. 9.2), shared by the path tracer, glossy
/// receivers and direct lighting's light-point MIS.
#include <cmath>

namespace pbgi {

/// Veach's power heuristic (beta = 2) for n_a samples of density pdf_a against n_b of pdf_b, in
/// double so that a mirror-like lobe's density neither overflows nor gives NaN.
inline double power_weight(double n_a, double pdf_a, double n_b, double pdf_b) {
    const double a = n_a * pdf_a * n_a * pdf_a, b = n_b * pdf_b * n_b * pdf_b;
    if (!(a > 0.0)) return 0.0;
    if (std::isinf(a)) return std::isinf(b) ? 0.5 : 1.0;
    return a / (a + b);
}

/// The one-sample-each form: the weight of the strategy with density `pdf_a` against `pdf_b`.
inline float power_heuristic(float pdf_a, float pdf_b) {
    return float(power_weight(1.0, pdf_a, 1.0, pdf_b));
}

}  // namespace pbgi
