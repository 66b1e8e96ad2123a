#include "materials/bsdf.h"

namespace murk {

std::unique_ptr<Material> makeMaterial(const MaterialDesc& d) {
  switch (d.type) {
    case MaterialDesc::Type::Diffuse: return makeDiffuse(d);
    case MaterialDesc::Type::Mirror: return makeMirror(d);
    case MaterialDesc::Type::Glass: return makeGlass(d);
  }
  return nullptr;
}

}  // namespace murk
