// SPDX-License-Identifier: AGPL-3.0-or-later
#pragma once

// Local wall thickness in 2D, as BoneJ's Thickness (Hildebrand and
// Rüegsegger 1997) defines it in 3D: at every wall pixel, the diameter of the
// largest disc that lies inside the wall and contains the pixel.
//
// The disc around wall pixel q reaches the nearest lumen pixel centre: its
// radius is the Euclidean distance transform d(q) and it contains the pixel
// centres p with |p - q| < d(q), a diameter of 2 d(q) - 1 pixels (a straight
// wall of t pixels: t when t is odd, t - 1 when even). Only the discs on the
// distance ridge are painted: a disc whose pixel centres a neighbour's disc
// holds adds nothing (tested on the centres, not the continuous discs); on
// a sampled map (stride > 1), nor does one whose sampled centres it holds.
// Outside the coverage the wall is taken to go on; a disc that would reach
// beyond the coverage or the image is not trusted, and no pixel it contains
// is measured (the wall beyond is unknown). Of the discs centred outside the
// coverage only those within two pixels of it are painted: a deeper one
// reaches no further in, as the distance to the nearest lumen grows no
// faster than the depth (so the cost does not grow with the uncovered area).

#include <opencv2/core/mat.hpp>

namespace wood3d::anatomy {

// `wall` CV_8UC1 nonzero = wall; `coverage` empty (all) or CV_8UC1 nonzero =
// covered. Returns CV_32F: the local thickness in pixels at measured wall
// pixels, 0 elsewhere. With `stride` s > 1 (a power of two up to 16; others
// are rounded down to one) only every s-th pixel of every
// s-th row is painted (the map is ceil(W/s) x ceil(H/s), element (Y, X) the
// pixel (s X, s Y), with the same value as in the full map): a sample for
// the distribution at a fraction of the cost, the discs themselves found at
// full resolution.
cv::Mat local_thickness(const cv::Mat& wall, const cv::Mat& coverage, int stride = 1);
// The same into `out`, whose buffer is reused when it has the size already.
void local_thickness(const cv::Mat& wall, const cv::Mat& coverage, int stride, cv::Mat& out);

}  // namespace wood3d::anatomy
