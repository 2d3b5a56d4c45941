#pragma once
// How far a level's tube guarantee is proven: the three states every report (sets.json,
// summary.json, Python, `validate`, `design`) uses.
//   certified  an LP/inclusion proof the code checked: A_K E (+) W subset E (tube/certificate.hpp)
//              for the error dynamics the level really has, with every set it relies on computed
//              exactly (no sampled bound anywhere in the chain);
//   sampled    the same proof, but relative to a bound that was sampled, not proven: a model-error
//              box R, a Parent's W^P checked against samples of the model below, the input margin
//              of a compensated ancillary law. The note says which bound and how it was sampled;
//   none       no proof: the certificate fails, or its premise (the error dynamics, the
//              disturbance set) does not hold; the note says why.
#include <string>

namespace pcmpc::tube {

enum class Guarantee { None = 0, Sampled = 1, Certified = 2 };

inline const char* toString(Guarantee g) {
  switch (g) {
    case Guarantee::Certified: return "certified";
    case Guarantee::Sampled: return "sampled";
    case Guarantee::None: return "none";
  }
  return "none";
}

/// A guarantee state with what qualifies it: for `sampled` which bounds were sampled, for `none`
/// why there is no proof (several reasons joined by "; ").
struct GuaranteeState {
  Guarantee state = Guarantee::None;
  std::string note;

  bool holds() const { return state != Guarantee::None; }
  bool certified() const { return state == Guarantee::Certified; }
  /// Lowers the state to `g` when `g` is weaker and adds `why` to the note; a reason of the state
  /// the level ends in is kept, a weaker one replaces the notes of a stronger one.
  void lower(Guarantee g, const std::string& why) {
    if (g > state) return;
    if (g < state) {
      state = g;
      note = why;
    } else if (!why.empty()) {
      note += (note.empty() ? "" : "; ") + why;
    }
  }
};

}  // namespace pcmpc::tube
