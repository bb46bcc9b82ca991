params = Parameters()
params.add('grip_height', 30.0, min=15.0, max=60.0, semantic_type='capsule_height')
params.add('grip_offset', 20.0, min=10.0, max=40.0, expression='ring_major_radius', semantic_type='grip_offset')
params.add('grip_radius', 5.0, min=2.5, max=10.0, semantic_type='capsule_radius')
params.add('ring_major_radius', 20.0, min=10.0, max=40.0, semantic_type='ring_radius')
params.add('ring_minor_radius', 4.0, min=2.0, max=8.0, semantic_type='ring_tube_radius')

part = Part('sample_0000109', category='ring_handle', parameters=params, seed=109, sample_id='sample_0000109', units='mm')
torus = part.torus(name='ring', major_radius=params['ring_major_radius'], minor_radius=params['ring_minor_radius'], semantic_type='handle_ring')
capsule = part.capsule(name='grip', radius=params['grip_radius'], height=params['grip_height'], semantic_type='grip_body')
moved = part.translate(name='grip_place', target=capsule, offset=[params['grip_offset'], 0.0, 0.0], semantic_type='grip_placement')
join = part.boolean_join(name='handle', target=torus, tool=moved, semantic_type='handle_union')

__all__ = ['part']
