#include "protocols/protocol.hpp"

#include "protocols/fixed_volume.hpp"

namespace grains {

std::unique_ptr<Protocol> make_protocol(const Scene& scene) {
  switch (scene.protocol.type) {
    case ProtocolType::FixedVolume:
      return std::make_unique<FixedVolume>(scene.protocol.shear_rate);
  }
  return nullptr;
}

}  // namespace grains
