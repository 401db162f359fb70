stations:
- name: ws-1
  kind: workstation
  x: 4.5
  y: 18.5
- name: ws-2
  kind: workstation
  x: 11.5
  y: 18.5
- name: ws-3
  kind: workstation
  x: 18.5
  y: 18.5
- name: ws-4
  kind: workstation
  x: 4.5
  y: 11.5
- name: ws-5
  kind: workstation
  x: 11.5
  y: 11.5
- name: ws-6
  kind: workstation
  x: 18.5
  y: 11.5
- name: charger-1
  kind: charger
  x: 2.5
  y: 0.5
- name: charger-2
  kind: charger
  x: 5.5
  y: 0.5
- name: charger-3
  kind: charger
  x: 8.5
  y: 0.5
- name: dock-1
  kind: dock
  x: 39.5
  y: 12.5
- name: dock-2
  kind: dock
  x: 39.5
  y: 11.5
- name: rack-1a
  kind: storage
  x: 32.5
  y: 20.5
- name: rack-1b
  kind: storage
  x: 35.5
  y: 20.5
- name: rack-2a
  kind: storage
  x: 32.5
  y: 17.5
- name: rack-2b
  kind: storage
  x: 35.5
  y: 17.5
- name: rack-3a
  kind: storage
  x: 32.5
  y: 14.5
- name: rack-3b
  kind: storage
  x: 35.5
  y: 14.5
- name: rack-4a
  kind: storage
  x: 32.5
  y: 7.5
- name: rack-4b
  kind: storage
  x: 35.5
  y: 7.5
- name: rack-5a
  kind: storage
  x: 32.5
  y: 4.5
- name: rack-5b
  kind: storage
  x: 35.5
  y: 4.5
- name: rack-6a
  kind: storage
  x: 32.5
  y: 1.5
- name: rack-6b
  kind: storage
  x: 35.5
  y: 1.5
