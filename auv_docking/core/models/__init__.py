"""The models of the world: the vehicle, the ocean current, the USBL and its fixes."""
