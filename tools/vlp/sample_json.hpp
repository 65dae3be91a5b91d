#pragma once
// The pipeline's samples as JSON (vlp echo, vlp replay --print). Non-finite numbers are
// null; `full` = false abbreviates sample blocks (count and the first 8 values) and
// noise estimates (number of Allan points instead of the curve).
#include <nlohmann/json.hpp>

#include "vlp.h"

namespace vlp::tool {

nlohmann::json to_json(const vlp_SampleBlock& s, bool full);
nlohmann::json to_json(const vlp_AcquireStatus& s, bool full);
nlohmann::json to_json(const vlp_RssFrame& s, bool full);
nlohmann::json to_json(const vlp_NoiseEstimate& s, bool full);
nlohmann::json to_json(const vlp_Fix& s, bool full);
nlohmann::json to_json(const vlp_TrackState& s, bool full);
nlohmann::json to_json(const vlp_Truth& s, bool full);
nlohmann::json to_json(const vlp_Heading& s, bool full);

}  // namespace vlp::tool
