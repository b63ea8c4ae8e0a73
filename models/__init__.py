"""The MJCF files of the vehicle and its scene, installed as the package data ``armftc.models``
(see ``armftc.vehicles.assets``)."""
