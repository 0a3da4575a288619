#pragma once
// grains campaign status: job counts per state (SQL counts over indexes, fast at 10^5 jobs),
// the running jobs and who holds them, and the failures with their errors.
#include <optional>
#include <string>

#include "campaign/campaign_spec.hpp"
#include "campaign/store.hpp"

namespace grains::campaign {

// spec: the campaign file when status was asked for one (else every campaign in the store).
std::string status_report(Store& store, const std::optional<CampaignSpec>& spec, std::size_t max_listed = 20);

}  // namespace grains::campaign
