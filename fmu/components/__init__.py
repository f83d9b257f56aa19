"""One thin component per law and for the plant (DESIGN.md's table); no law lives here."""

from .admittance import AdmittanceComponent
from .constant import ConstantWrenches
from .contact_qp import ContactQPComponent
from .empc import EMPCComponent
from .estimator import EstimatorComponent
from .mpc import MPCComponent
from .observer import ObserverComponent
from .plant import PlantComponent
from .reference import ReferenceComponent

BUILTIN = {
    "plant": PlantComponent,
    "reference": ReferenceComponent,
    "observer": ObserverComponent,
    "mpc": MPCComponent,
    "contact_qp": ContactQPComponent,
    "admittance": AdmittanceComponent,
    "empc": EMPCComponent,
    "constant_wrenches": ConstantWrenches,
    "estimator": EstimatorComponent,
}
